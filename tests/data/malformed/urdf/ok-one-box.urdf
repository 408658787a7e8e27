<?xml version="1.0"?>
<robot name="fuzz">
  <link name="base"><visual><geometry><box size="0.4 0.3 0.2"/></geometry></visual></link>
</robot>
