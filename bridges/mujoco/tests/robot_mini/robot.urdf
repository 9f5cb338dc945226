<?xml version="1.0"?>
<!-- Tree order deliberately differs from the MJCF's: right_hip comes first. -->
<robot name="mini_biped">
  <link name="base"/>
  <link name="right_leg"/>
  <link name="left_leg"/>
  <link name="imu_link"/>
  <joint name="imu_joint" type="fixed"><parent link="base"/><child link="imu_link"/></joint>
  <joint name="right_hip" type="revolute"><parent link="base"/><child link="right_leg"/><axis xyz="0 1 0"/><limit lower="-1.5" upper="1.5" effort="20" velocity="20"/></joint>
  <joint name="left_hip" type="revolute"><parent link="base"/><child link="left_leg"/><axis xyz="0 1 0"/><limit lower="-1.5" upper="1.5" effort="20" velocity="20"/></joint>
</robot>
