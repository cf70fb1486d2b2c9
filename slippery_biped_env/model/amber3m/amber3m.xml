<!--
  AMBER-3M, point-foot version: a planar five-link biped (torso, two thighs, two shins).

  Every number below is sourced in README.md next to this file (the public AMBER-3M URDF); the
  deviations from that source are listed there too. Units are SI (m, kg, kg m^2, rad, N m).

  Generalised coordinates (MuJoCo order): root_x, root_z, torso_pitch, left_hip, left_knee,
  right_hip, right_knee. The root frame is the hip joint (both hips share one axis), so root_x and
  root_z are the hip's horizontal and vertical position. All hinges turn about +y: a positive
  torso_pitch leans the torso forward, a positive hip angle swings the thigh backward, a positive
  knee angle flexes the knee (the shin folds backward).
-->
<mujoco model="amber3m">
  <!-- Inertias are given explicitly for every body: the geoms are for looks and ground contact. -->
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>

  <!-- 0.5 ms: the reference controllers run at 1-2 kHz on the robot. -->
  <option timestep="0.0005" gravity="0 0 -9.81" integrator="RK4"/>

  <default>
    <joint type="hinge" axis="0 1 0" damping="0" frictionloss="0"/>
    <geom contype="0" conaffinity="0" group="1"/>
    <motor ctrlrange="-40 40" gear="1"/>
    <default class="leg_joint">
      <!-- reflected rotor inertia: 5.1e-5 kg m^2 x (640/7)^2 -->
      <joint armature="0.4263"/>
    </default>
  </default>

  <visual>
    <global offwidth="1280" offheight="960"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.7 0.85" rgb2="0.1 0.15 0.2"
      width="512" height="512"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.82 0.80" rgb2="0.70 0.70 0.68"
      width="512" height="512" mark="edge" markrgb="0.6 0.6 0.6"/>
    <material name="ground" texture="grid" texrepeat="1 1" texuniform="true" reflectance="0.05"/>
    <material name="torso" rgba="0.20 0.30 0.50 1"/>
    <material name="left" rgba="0.80 0.45 0.20 1"/>
    <material name="right" rgba="0.35 0.60 0.35 1"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 -2 4" dir="0 0.4 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="ground" contype="1" conaffinity="1"
      group="0"/>

    <!-- Standing height 1.373 m = thigh 0.4064 + shin 0.4667 below the hip, torso 0.4999 above. -->
    <body name="torso" pos="0 0 0.8731">
      <camera name="track" mode="trackcom" pos="0 -3.2 0.1" xyaxes="1 0 0 0 0 1"/>
      <joint name="root_x" type="slide" axis="1 0 0"/>
      <joint name="root_z" type="slide" axis="0 0 1"/>
      <joint name="torso_pitch" type="hinge" axis="0 1 0"/>
      <!-- I_yy from the URDF; the out-of-plane entries play no part in planar motion. -->
      <inertial pos="0 0 0.21483" mass="13.0" diaginertia="0.1940 0.1940 0.1940"/>
      <geom name="torso" type="box" pos="0 0 0.25" size="0.06 0.09 0.25" material="torso"/>
      <geom name="hip_axle" type="cylinder" fromto="0 -0.12 0 0 0.12 0" size="0.03" material="torso"/>
      <!-- The top of the torso (0.4999 m above the hip): the walking task's torso-on-ground test. -->
      <site name="torso_top" pos="0 0 0.4999" size="0.015"/>

      <body name="left_thigh" pos="0 0 0">
        <joint name="left_hip" class="leg_joint" range="-1.6 1.6"/>
        <inertial pos="0 0 -0.1494" mass="3.4261" diaginertia="0.0389 0.0389 0.0389"/>
        <geom name="left_thigh" type="capsule" fromto="0 -0.06 0 0 -0.06 -0.4064" size="0.03"
          material="left"/>
        <body name="left_shin" pos="0 0 -0.4064">
          <joint name="left_knee" class="leg_joint" range="-0.1 1.5"/>
          <inertial pos="0 0 -0.171885" mass="0.85216"
            diaginertia="0.019286025 0.019286025 0.019286025"/>
          <geom name="left_shin" type="capsule" fromto="0 -0.06 0 0 -0.06 -0.4467" size="0.02"
            material="left"/>
          <!-- Contact sphere for MuJoCo's own contact; its lowest point is the point foot. -->
          <geom name="left_foot" type="sphere" pos="0 -0.06 -0.4567" size="0.01" material="left"
            contype="1" conaffinity="1" group="0"/>
          <site name="left_foot" pos="0 0 -0.4667" size="0.012"/>
        </body>
      </body>

      <body name="right_thigh" pos="0 0 0">
        <joint name="right_hip" class="leg_joint" range="-1.6 1.6"/>
        <inertial pos="0 0 -0.1494" mass="3.4261" diaginertia="0.0389 0.0389 0.0389"/>
        <geom name="right_thigh" type="capsule" fromto="0 0.06 0 0 0.06 -0.4064" size="0.03"
          material="right"/>
        <body name="right_shin" pos="0 0 -0.4064">
          <joint name="right_knee" class="leg_joint" range="-0.1 1.5"/>
          <inertial pos="0 0 -0.171885" mass="0.85216"
            diaginertia="0.019286025 0.019286025 0.019286025"/>
          <geom name="right_shin" type="capsule" fromto="0 0.06 0 0 0.06 -0.4467" size="0.02"
            material="right"/>
          <geom name="right_foot" type="sphere" pos="0 0.06 -0.4567" size="0.01" material="right"
            contype="1" conaffinity="1" group="0"/>
          <site name="right_foot" pos="0 0 -0.4667" size="0.012"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="left_hip" joint="left_hip"/>
    <motor name="left_knee" joint="left_knee"/>
    <motor name="right_hip" joint="right_hip"/>
    <motor name="right_knee" joint="right_knee"/>
  </actuator>
</mujoco>
