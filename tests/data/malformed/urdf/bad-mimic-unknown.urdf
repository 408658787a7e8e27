<?xml version="1.0"?>
<robot name="fuzz">
  <link name="a"/><link name="b"/>
  <joint name="j" type="continuous"><parent link="a"/><child link="b"/><mimic joint="nope"/></joint>
</robot>
