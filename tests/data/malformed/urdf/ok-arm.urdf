<?xml version="1.0"?>
<robot name="fuzz">
  <link name="base"><visual><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.1" length="0.1"/></geometry></visual></link>
  <link name="upper"><visual><origin xyz="0 0 0.25"/><geometry><capsule radius="0.05" length="0.4"/></geometry></visual></link>
  <link name="fore"><collision><geometry><box size="1 1 1"/></geometry></collision><visual><origin xyz="0.2 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.04" length="0.4"/></geometry></visual></link>
  <link name="slide"><visual><geometry><sphere radius="0.06"/></geometry></visual></link>
  <link name="finger"><visual><geometry><box size="0.02 0.02 0.08"/></geometry></visual></link>
  <link name="tool"/>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="elbow" type="continuous"><parent link="upper"/><child link="fore"/><origin xyz="0 0 0.5"/><axis xyz="0 2 0"/></joint>
  <joint name="extend" type="prismatic"><parent link="fore"/><child link="slide"/><origin xyz="0.4 0 0"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="grip" type="revolute"><parent link="slide"/><child link="finger"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/><mimic joint="shoulder" multiplier="-2" offset="0.1"/></joint>
  <joint name="flange" type="fixed"><parent link="slide"/><child link="tool"/><origin xyz="0.1 0 0" rpy="0.1 0.2 0.3"/></joint>
</robot>
