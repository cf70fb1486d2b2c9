<!--
  Painleve's rod: a uniform rod (mass 1 kg, length 1 m, inertia m L^2 / 12 about its centre) free
  in the plane, touching the ground with one end. Its slip problem J_z D^-1 Jt^T is proportional to
  1 + 3 cos^2(th) - 3 mu sin(th) cos(th), th the angle from horizontal, which vanishes iff mu > 4/3,
  first at th = (pi - atan(mu)) / 2 = 63.43 deg for mu = 4/3.
  Body frame: x along the rod. A positive pitch turns the "tip" end (+x) down; "tail" is the other.
-->
<mujoco model="painleve_rod">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option gravity="0 0 -9.81"/>
  <worldbody>
    <body name="rod" pos="0 0 1">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="z" type="slide" axis="0 0 1"/>
      <joint name="pitch" type="hinge" axis="0 1 0"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.0833333333333333 0.0833333333333333 0.0833333333333333"/>
      <geom type="capsule" fromto="-0.5 0 0 0.5 0 0" size="0.01" contype="0" conaffinity="0"/>
      <site name="tip" pos="0.5 0 0"/>
      <site name="tail" pos="-0.5 0 0"/>
    </body>
  </worldbody>
</mujoco>
