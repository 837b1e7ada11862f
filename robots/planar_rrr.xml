<!-- The planar 3R arm of Ma (1996), section 3, as a MuJoCo model: the same arm as
     planar_rrr.urdf (l = 1 m, m = 10 kg uniform beams, Izz = m l^2 / 12, joints about z
     limited to +-2 pi rad, the end-effector site "ee" at the tip of link 3). -->
<mujoco model="planar_rrr">
  <compiler angle="radian" autolimits="true"/>
  <option gravity="0 0 -9.81"/>
  <worldbody>
    <body name="link1" pos="0 0 0">
      <joint name="joint1" type="hinge" axis="0 0 1" range="-6.283185307179586 6.283185307179586"/>
      <inertial pos="0.5 0 0" mass="10" diaginertia="0.008 0.8333333333333334 0.8333333333333334"/>
      <geom name="link1_beam" type="cylinder" fromto="0 0 0 1 0 0" size="0.04" rgba="0.85 0.33 0.1 1" mass="0"/>
      <geom name="link1_joint" type="sphere" size="0.06" rgba="0.85 0.33 0.1 1" mass="0"/>
      <body name="link2" pos="1 0 0">
        <joint name="joint2" type="hinge" axis="0 0 1" range="-6.283185307179586 6.283185307179586"/>
        <inertial pos="0.5 0 0" mass="10" diaginertia="0.008 0.8333333333333334 0.8333333333333334"/>
        <geom name="link2_beam" type="cylinder" fromto="0 0 0 1 0 0" size="0.04" rgba="0 0.45 0.74 1" mass="0"/>
        <geom name="link2_joint" type="sphere" size="0.06" rgba="0 0.45 0.74 1" mass="0"/>
        <body name="link3" pos="1 0 0">
          <joint name="joint3" type="hinge" axis="0 0 1" range="-6.283185307179586 6.283185307179586"/>
          <inertial pos="0.5 0 0" mass="10" diaginertia="0.008 0.8333333333333334 0.8333333333333334"/>
          <geom name="link3_beam" type="cylinder" fromto="0 0 0 1 0 0" size="0.04" rgba="0.47 0.67 0.19 1" mass="0"/>
          <geom name="link3_joint" type="sphere" size="0.06" rgba="0.47 0.67 0.19 1" mass="0"/>
          <site name="ee" pos="1 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="motor1" joint="joint1"/>
    <motor name="motor2" joint="joint2"/>
    <motor name="motor3" joint="joint3"/>
  </actuator>
</mujoco>
