<?xml version="1.0"?>
<robot name="fuzz">
  <link name="a"/><link name="b"><visual><origin rpy="1e300 -1e300 1e19"/><geometry><box size="1 1 1"/></geometry></visual></link>
  <joint name="j1" type="fixed"><parent link="a"/><child link="b"/><origin rpy="1e308 1e308 1e308"/></joint>
</robot>
