<?xml version="1.0"?>
<robot name="fuzz">
  <link name="a"><visual><geometry><mesh filename="meshes/arm.stl"/></geometry></visual></link>
</robot>
