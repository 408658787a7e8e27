<?xml version="1.0"?>
<robot name="fuzz">
  <link name="a"/><link name="b"/>
  <joint name="j" type="prismatic"><parent link="a"/><child link="b"/><axis xyz="NaN 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>
