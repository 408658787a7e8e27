<?xml version="1.0"?>
<robot name="fuzz">
  <link name="a"/>
  <joint name="j" type="fixed"><parent link="a"/><child link="nowhere"/></joint>
</robot>
