<!-- Minimal floating-base test robot for the stride MuJoCo bridge tests:
     a free base, two hinge legs with motors, an IMU site, foot touch sensors. -->
<mujoco model="mini_biped">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast"/>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <geom name="floor" type="plane" size="5 5 0.1" rgba="0.8 0.8 0.8 1"/>
    <body name="base" pos="0 0 0.6">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="5" diaginertia="0.05 0.04 0.03"/>
      <geom type="box" size="0.1 0.12 0.05" contype="0" conaffinity="0"/>
      <site name="imu" pos="0.02 0 0.01"/>
      <body name="left_leg" pos="0 0.1 -0.05">
        <joint name="left_hip" type="hinge" axis="0 1 0" range="-1.5 1.5" damping="0.05"/>
        <inertial pos="0 0 -0.2" mass="0.5" diaginertia="0.007 0.007 0.0005"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.4" size="0.02" contype="0" conaffinity="0"/>
        <geom name="left_foot" type="sphere" pos="0 0 -0.42" size="0.03"/>
        <site name="left_foot_site" pos="0 0 -0.42" size="0.035"/>
      </body>
      <body name="right_leg" pos="0 -0.1 -0.05">
        <joint name="right_hip" type="hinge" axis="0 1 0" range="-1.5 1.5" damping="0.05"/>
        <inertial pos="0 0 -0.2" mass="0.5" diaginertia="0.007 0.007 0.0005"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.4" size="0.02" contype="0" conaffinity="0"/>
        <geom name="right_foot" type="sphere" pos="0 0 -0.42" size="0.03"/>
        <site name="right_foot_site" pos="0 0 -0.42" size="0.035"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="left_hip_motor" joint="left_hip" gear="1" ctrlrange="-20 20" ctrllimited="true"/>
    <motor name="right_hip_motor" joint="right_hip" gear="2" ctrlrange="-10 10" ctrllimited="true"/>
  </actuator>
  <sensor>
    <framequat name="imu_quat" objtype="site" objname="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_acc" site="imu"/>
    <touch name="left_foot_touch" site="left_foot_site"/>
    <touch name="right_foot_touch" site="right_foot_site"/>
  </sensor>
</mujoco>
