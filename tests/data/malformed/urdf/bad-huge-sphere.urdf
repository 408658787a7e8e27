<?xml version="1.0"?>
<robot name="fuzz">
  <link name="base"><visual><geometry><sphere radius="1e300"/></geometry></visual></link>
</robot>
