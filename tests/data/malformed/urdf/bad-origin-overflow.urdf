<?xml version="1.0"?>
<robot name="fuzz">
  <link name="a"/><link name="b"/><link name="c"><visual><geometry><box size="1 1 1"/></geometry></visual></link>
  <joint name="j1" type="fixed"><parent link="a"/><child link="b"/><origin xyz="1.7e308 0 0"/></joint>
  <joint name="j2" type="fixed"><parent link="b"/><child link="c"/><origin xyz="1.7e308 0 0"/></joint>
</robot>
