<?xml version="1.0"?>
<robot name="fuzz">
  <link name="base"><visual><origin xyz="2 0 0"/><geometry><box size="1 1 1"/></geometry></visual></link>
</robot>
