<?xml version="1.0"?>
<robot name="fuzz">
  <link name="a"><visual><geometry><mesh filename="arm.obj" scale="1 0 1"/></geometry></visual></link>
</robot>
