<?xml version="1.0"?>
<robot name="fuzz">
  <link name="a"><visual><geometry><cylinder radius="-0.1" length="1"/></geometry></visual></link>
</robot>
