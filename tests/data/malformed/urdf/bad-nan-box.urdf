<?xml version="1.0"?>
<robot name="fuzz">
  <link name="a"><visual><geometry><box size="1 nan 1"/></geometry></visual></link>
</robot>
