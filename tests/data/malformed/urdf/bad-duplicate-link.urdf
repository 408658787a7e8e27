<?xml version="1.0"?>
<robot name="fuzz">
  <link name="a"/>
  <link name="a"/>
</robot>
