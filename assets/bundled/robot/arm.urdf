<?xml version="1.0"?>
<!-- The bundled scene's 7R arm (src/scene/bundled.rs): the KUKA LWR-IV's link lengths as
     Denavit-Hartenberg parameters T_i = Rz(q_i) Tz(d_i) Rx(alpha_i), every link a capsule
     (a cylinder and two spheres) around its axis, a 0.1 m tool past the flange and the pedestal
     the arm stands on. Link i is the frame after Rz(q_i); joint i+1 sits at Tz(d_i) Rx(alpha_i). -->
<robot name="bundled_arm">
  <link name="base">
    <visual><origin xyz="0 0 -0.25" rpy="0 0 0"/><geometry><box size="0.24 0.24 0.5"/></geometry></visual>
  </link>
  <link name="link1">
    <visual><origin xyz="0 0 0.155" rpy="0 0 0"/><geometry><cylinder radius="0.07" length="0.31"/></geometry></visual>
    <visual><origin xyz="0 0 0.0" rpy="0 0 0"/><geometry><sphere radius="0.07"/></geometry></visual>
    <visual><origin xyz="0 0 0.31" rpy="0 0 0"/><geometry><sphere radius="0.07"/></geometry></visual>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base"/><child link="link1"/>
    <origin xyz="0 0 0.0" rpy="0.0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96" upper="2.96" effort="100" velocity="2"/>
  </joint>
  <link name="link2">
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 0.31" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.09" upper="2.09" effort="100" velocity="2"/>
  </joint>
  <link name="link3">
    <visual><origin xyz="0 0 0.2" rpy="0 0 0"/><geometry><cylinder radius="0.065" length="0.4"/></geometry></visual>
    <visual><origin xyz="0 0 0.0" rpy="0 0 0"/><geometry><sphere radius="0.065"/></geometry></visual>
    <visual><origin xyz="0 0 0.4" rpy="0 0 0"/><geometry><sphere radius="0.065"/></geometry></visual>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="0 0 0.0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96" upper="2.96" effort="100" velocity="2"/>
  </joint>
  <link name="link4">
  </link>
  <joint name="joint4" type="revolute">
    <parent link="link3"/><child link="link4"/>
    <origin xyz="0 0 0.4" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.09" upper="2.09" effort="100" velocity="2"/>
  </joint>
  <link name="link5">
    <visual><origin xyz="0 0 0.195" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.39"/></geometry></visual>
    <visual><origin xyz="0 0 0.0" rpy="0 0 0"/><geometry><sphere radius="0.06"/></geometry></visual>
    <visual><origin xyz="0 0 0.39" rpy="0 0 0"/><geometry><sphere radius="0.06"/></geometry></visual>
  </link>
  <joint name="joint5" type="revolute">
    <parent link="link4"/><child link="link5"/>
    <origin xyz="0 0 0.0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96" upper="2.96" effort="100" velocity="2"/>
  </joint>
  <link name="link6">
  </link>
  <joint name="joint6" type="revolute">
    <parent link="link5"/><child link="link6"/>
    <origin xyz="0 0 0.39" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.09" upper="2.09" effort="100" velocity="2"/>
  </joint>
  <link name="link7">
    <visual><origin xyz="0 0 0.039" rpy="0 0 0"/><geometry><cylinder radius="0.055" length="0.078"/></geometry></visual>
    <visual><origin xyz="0 0 0.0" rpy="0 0 0"/><geometry><sphere radius="0.055"/></geometry></visual>
    <visual><origin xyz="0 0 0.078" rpy="0 0 0"/><geometry><sphere radius="0.055"/></geometry></visual>
    <visual><origin xyz="0 0 0.128" rpy="0 0 0"/><geometry><cylinder radius="0.04" length="0.1"/></geometry></visual>
    <visual><origin xyz="0 0 0.078" rpy="0 0 0"/><geometry><sphere radius="0.04"/></geometry></visual>
    <visual><origin xyz="0 0 0.178" rpy="0 0 0"/><geometry><sphere radius="0.04"/></geometry></visual>
  </link>
  <joint name="joint7" type="revolute">
    <parent link="link6"/><child link="link7"/>
    <origin xyz="0 0 0.0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96" upper="2.96" effort="100" velocity="2"/>
  </joint>
  <link name="tool_tip"/>
  <joint name="tool" type="fixed">
    <parent link="link7"/><child link="tool_tip"/>
    <origin xyz="0 0 0.178" rpy="0 0 0"/>
  </joint>
</robot>
