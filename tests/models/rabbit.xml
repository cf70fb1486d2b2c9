<!--
  RABBIT, the five-link planar biped of Chevallereau et al., "RABBIT: a testbed for advanced
  control theory", IEEE Control Systems Magazine 23(5), 2003 (Table 1), as tabulated again in
  Westervelt et al., "Feedback Control of Dynamic Bipedal Robot Locomotion" (2007):
    torso 12 kg, 0.625 m, centre of mass 0.24 m above the hip, 1.33 kg m^2;
    femur 6.8 kg, 0.4 m, centre of mass 0.11 m below the hip, 0.47 kg m^2;
    tibia 3.2 kg, 0.4 m, centre of mass 0.24 m below the knee, 0.20 kg m^2;
    rotor inertia 3.32e-4 kg m^2 through a 50:1 gear, so 0.83 kg m^2 reflected.
  A test model only. It is written differently from AMBER-3M on purpose, to show the dynamics
  builder reads MuJoCo's conventions rather than one file's: the torso frame sits at the torso's
  centre of mass with the pitch hinge anchored 0.24 m below it, the knees turn about -y, the
  right hip has a non-zero reference angle, a thigh frame is rotated, and the motors act through a
  50:1 gear.
-->
<mujoco model="rabbit">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>
  <option timestep="0.001" gravity="0 0 -9.81"/>
  <default>
    <joint type="hinge" axis="0 1 0"/>
    <geom contype="0" conaffinity="0"/>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 0.05"/>
    <body name="torso" pos="0 0 1.04">
      <joint name="root_x" type="slide" axis="1 0 0"/>
      <joint name="root_z" type="slide" axis="0 0 1"/>
      <joint name="torso_pitch" pos="0 0 -0.24"/>
      <inertial pos="0 0 0" mass="12" diaginertia="1.33 1.33 1.33"/>
      <geom type="capsule" fromto="0 0 -0.24 0 0 0.385" size="0.03"/>
      <body name="left_femur" pos="0 0 -0.24">
        <joint name="left_hip" armature="0.83"/>
        <inertial pos="0 0 -0.11" mass="6.8" diaginertia="0.47 0.47 0.47"/>
        <body name="left_tibia" pos="0 0 -0.4">
          <joint name="left_knee" axis="0 -1 0" armature="0.83"/>
          <inertial pos="0 0 -0.24" mass="3.2" diaginertia="0.20 0.20 0.20"/>
          <site name="left_foot" pos="0 0 -0.4"/>
        </body>
      </body>
      <!-- The same leg, its frame turned by 0.3 rad and its hip angle measured from -0.3 rad. -->
      <body name="right_femur" pos="0 0 -0.24" euler="0 0.3 0">
        <joint name="right_hip" armature="0.83" ref="-0.3"/>
        <inertial pos="0 0 -0.11" mass="6.8" diaginertia="0.47 0.47 0.47"/>
        <body name="right_tibia" pos="0 0 -0.4">
          <joint name="right_knee" axis="0 -1 0" armature="0.83"/>
          <inertial pos="0 0 -0.24" mass="3.2" diaginertia="0.20 0.20 0.20"/>
          <site name="right_foot" pos="0 0 -0.4"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="left_hip" joint="left_hip" gear="50" ctrlrange="-3 3"/>
    <motor name="left_knee" joint="left_knee" gear="50" ctrlrange="-3 3"/>
    <motor name="right_hip" joint="right_hip" gear="50" ctrlrange="-3 3"/>
    <motor name="right_knee" joint="right_knee" gear="50" ctrlrange="-3 3"/>
  </actuator>
</mujoco>
