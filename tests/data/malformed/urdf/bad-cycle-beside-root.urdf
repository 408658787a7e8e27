<?xml version="1.0"?>
<robot name="fuzz">
  <link name="a"/><link name="b"/><link name="c"/><link name="d"/>
  <joint name="j1" type="fixed"><parent link="a"/><child link="b"/></joint>
  <joint name="j2" type="fixed"><parent link="c"/><child link="d"/></joint>
  <joint name="j3" type="fixed"><parent link="d"/><child link="c"/></joint>
</robot>
