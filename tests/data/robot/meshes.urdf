<?xml version="1.0"?>
<robot name="meshes">
  <link name="a">
    <collision><geometry><mesh filename="package://my_robot/meshes/cube.stl"/></geometry></collision>
  </link>
</robot>
