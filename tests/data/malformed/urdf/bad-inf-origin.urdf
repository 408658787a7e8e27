<?xml version="1.0"?>
<robot name="fuzz">
  <link name="a"/><link name="b"/>
  <joint name="j" type="fixed"><parent link="a"/><child link="b"/><origin xyz="0 inf 0"/></joint>
</robot>
