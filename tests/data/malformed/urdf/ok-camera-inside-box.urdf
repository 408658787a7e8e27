<?xml version="1.0"?>
<robot name="fuzz">
  <link name="base"><visual><geometry><box size="5 5 5"/></geometry></visual></link>
</robot>
