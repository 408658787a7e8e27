<?xml version="1.0"?>
<robot name="fuzz">
  <link name="base"><visual><origin xyz="1.9995 0 0"/><geometry><box size="0.002 0.5 0.5"/></geometry></visual></link>
</robot>
