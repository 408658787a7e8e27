<?xml version="1.0"?>
<robot name="fuzz">
  <link name="base"><visual><geometry><box size="1e300 1e300 1e300"/></geometry></visual></link>
</robot>
