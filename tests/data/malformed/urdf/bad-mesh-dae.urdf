<?xml version="1.0"?>
<robot name="fuzz">
  <link name="a"><visual><geometry><mesh filename="arm.dae"/></geometry></visual></link>
</robot>
