<?xml version="1.0"?>
<robot name="fuzz">
  <link name="a"/><link name="b"/><link name="c"/>
  <joint name="f" type="fixed"><parent link="a"/><child link="b"/></joint>
  <joint name="j" type="continuous"><parent link="b"/><child link="c"/><mimic joint="f"/></joint>
</robot>
