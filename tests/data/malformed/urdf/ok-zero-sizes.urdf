<?xml version="1.0"?>
<robot name="fuzz">
  <link name="base"><visual><geometry><box size="0 1 1"/></geometry></visual><visual><geometry><sphere radius="0"/></geometry></visual><visual><geometry><capsule radius="0.1" length="0"/></geometry></visual></link>
</robot>
