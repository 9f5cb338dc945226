<!-- GENERATED from robot.urdf by robots/urdf_to_mjcf.py (via make_robots.py). Do not edit by hand. -->
<mujoco model="point_foot">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true" />
  <!-- Solver settings, on purpose: 1 kHz like the controller; implicitfast integrates joint damping/PD-like velocity terms stably at no extra cost; elliptic friction cones with impratio 10 make foot/wheel contacts stick instead of creeping; Newton solver with 100 iterations and a tight tolerance so contact forces are converged each step. -->
  <option timestep="0.001" integrator="implicitfast" cone="elliptic" impratio="10" solver="Newton" iterations="100" ls_iterations="50" tolerance="1e-10" gravity="0 0 -9.81" />
  <size memory="10M" />
  <default>
    <!-- armature, damping, frictionloss 0 so M matches pinocchio exactly -->
    <joint armature="0" damping="0" frictionloss="0" />
    <motor gear="1" />
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" rgba="0.7 0.7 0.75 1" />
    </default>
    <default class="collision">
      <!-- robot geoms collide with the floor only (contype 2 vs floor conaffinity 2), never with each other -->
      <geom contype="2" conaffinity="1" condim="3" group="3" friction="1.0 0.005 0.0001" rgba="0.9 0.4 0.2 0.5" />
    </default>
  </default>
  <visual>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6" />
  </visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" width="512" height="512" rgb1="0.25 0.3 0.35" rgb2="0.35 0.4 0.45" />
    <material name="grid" texture="grid" texrepeat="8 8" reflectance="0.1" />
  </asset>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true" />
    <geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="1" conaffinity="2" condim="3" friction="1.0 0.005 0.0001" />
    <body name="base" pos="0 0 0.815624">
      <freejoint name="root" />
      <inertial pos="0.033 0.003 0.035" mass="9.6" fullinertia="0.08607882468378734 0.0707624988957356 0.09275867642047705 0.00033297495633376135 -0.0001827442906920983 -0.0008856930098524394" />
      <geom type="box" size="0.11 0.13 0.1" pos="0 0 0.03" class="visual" />
      <geom name="base_collision" type="box" size="0.11 0.13 0.1" pos="0 0 0.03" class="collision" />
      <site name="imu" pos="0.02 0 0.05" size="0.01" />
      <body name="left_hip" pos="0 0.105 -0.1">
        <joint name="left_hip_abduction" type="hinge" axis="1.0 0 0" range="-0.5 0.6" />
        <inertial pos="-0.025 0.012 -0.07" mass="1.5" fullinertia="0.003998602827740535 0.004441020826064485 0.0020603763461949816 1.316552465362545e-05 -5.5322922936695835e-05 0.0001447253378020158" />
        <geom type="box" size="0.05 0.04 0.08" pos="0 0 -0.06" class="visual" />
        <body name="left_thigh" pos="0 0 -0.12">
          <joint name="left_hip_flexion" type="hinge" axis="0 1.0 0" range="-1.2 1.6" />
          <inertial pos="0.004 0.014 -0.11" mass="1.9" fullinertia="0.015021238965660166 0.015012920489110633 0.0015691738785625384 -7.702360291847953e-06 -0.00024864601582935485 -0.0004168497898493484" />
          <geom type="box" size="0.03 0.03 0.15" pos="0 0 -0.15" class="visual" />
          <body name="left_shank" pos="0 0 -0.3">
            <joint name="left_knee" type="hinge" axis="0 1.0 0" range="-2.6 0.1" />
            <inertial pos="0.005454545454545454 -0.002727272727272727 -0.14054545454545456" mass="1.1" fullinertia="0.010396845930814544 0.010407805039474718 0.00047628963577134266 -4.280082461724474e-06 0.0001964950852682834 0.0001952192500977646" />
            <geom type="box" size="0.02 0.02 0.15" pos="0 0 -0.15" class="visual" />
            <geom type="sphere" size="0.032" pos="0 0 -0.3" class="visual" />
            <geom name="left_foot_collision" type="sphere" size="0.032" pos="0 0 -0.3" class="collision" />
            <site name="left_foot" pos="0 0 -0.3" size="0.01" />
          </body>
        </body>
      </body>
      <body name="right_hip" pos="0 -0.105 -0.1">
        <joint name="right_hip_abduction" type="hinge" axis="1.0 0 0" range="-0.6 0.5" />
        <inertial pos="-0.025 -0.012 -0.07" mass="1.5" fullinertia="0.003998602827740535 0.004441020826064485 0.0020603763461949816 -1.316552465362545e-05 -5.5322922936695835e-05 -0.0001447253378020158" />
        <geom type="box" size="0.05 0.04 0.08" pos="0 0 -0.06" class="visual" />
        <body name="right_thigh" pos="0 0 -0.12">
          <joint name="right_hip_flexion" type="hinge" axis="0 1.0 0" range="-1.2 1.6" />
          <inertial pos="0.004 -0.014 -0.11" mass="1.9" fullinertia="0.015021238965660166 0.015012920489110633 0.0015691738785625384 7.702360291847953e-06 -0.00024864601582935485 0.0004168497898493484" />
          <geom type="box" size="0.03 0.03 0.15" pos="0 0 -0.15" class="visual" />
          <body name="right_shank" pos="0 0 -0.3">
            <joint name="right_knee" type="hinge" axis="0 1.0 0" range="-2.6 0.1" />
            <inertial pos="0.005454545454545454 0.002727272727272727 -0.14054545454545456" mass="1.1" fullinertia="0.010396845930814544 0.010407805039474718 0.00047628963577134266 4.280082461724474e-06 0.0001964950852682834 -0.0001952192500977646" />
            <geom type="box" size="0.02 0.02 0.15" pos="0 0 -0.15" class="visual" />
            <geom type="sphere" size="0.032" pos="0 0 -0.3" class="visual" />
            <geom name="right_foot_collision" type="sphere" size="0.032" pos="0 0 -0.3" class="collision" />
            <site name="right_foot" pos="0 0 -0.3" size="0.01" />
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="left_hip_abduction" joint="left_hip_abduction" ctrlrange="-80.0 80.0" forcerange="-80.0 80.0" />
    <motor name="left_hip_flexion" joint="left_hip_flexion" ctrlrange="-80.0 80.0" forcerange="-80.0 80.0" />
    <motor name="left_knee" joint="left_knee" ctrlrange="-80.0 80.0" forcerange="-80.0 80.0" />
    <motor name="right_hip_abduction" joint="right_hip_abduction" ctrlrange="-80.0 80.0" forcerange="-80.0 80.0" />
    <motor name="right_hip_flexion" joint="right_hip_flexion" ctrlrange="-80.0 80.0" forcerange="-80.0 80.0" />
    <motor name="right_knee" joint="right_knee" ctrlrange="-80.0 80.0" forcerange="-80.0 80.0" />
  </actuator>
  <sensor>
    <gyro name="imu_gyro" site="imu" />
    <accelerometer name="imu_acc" site="imu" />
    <framequat name="imu_quat" objtype="site" objname="imu" />
  </sensor>
  <keyframe>
    <key name="standing" qpos="0 0 0.815624 1.0 0 0 0 0 0.35 -0.7 0 0.35 -0.7" />
  </keyframe>
</mujoco>
