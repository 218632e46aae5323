<?xml version="1.0"?>
<!-- Small warehouse differential-drive base for the APSO stack.
     Base frame: midpoint of the wheel axle, x forward, z up, at axle height (0.05 m).
     Footprint: a cylinder of radius 0.19 m (planning clearance 0.25 m minus a 0.06 m margin).
     Two driven wheels (radius 0.05 m, track 0.30 m) and one frictionless caster behind the axle,
     so the load rests on three points (statically determinate). Total mass 14.2 kg. -->
<robot name="apso_diff_drive">
  <material name="body_blue"><color rgba="0.10 0.35 0.75 1"/></material>
  <material name="tyre_black"><color rgba="0.08 0.08 0.08 1"/></material>
  <material name="caster_grey"><color rgba="0.6 0.6 0.6 1"/></material>

  <link name="base">
    <!-- centre of mass 3 cm behind the axle: the caster (13 cm behind) carries ~23 % of the load -->
    <inertial>
      <origin xyz="-0.03 0 0.07"/>
      <mass value="13.0"/>
      <inertia ixx="0.161" ixy="0" ixz="0" iyy="0.161" iyz="0" izz="0.235"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.07"/>
      <geometry><cylinder radius="0.19" length="0.2"/></geometry>
      <material name="body_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.07"/>
      <geometry><cylinder radius="0.19" length="0.2"/></geometry>
    </collision>
  </link>

  <link name="wheel_left">
    <inertial>
      <mass value="0.5"/>
      <inertia ixx="0.00035" ixy="0" ixz="0" iyy="0.000625" iyz="0" izz="0.00035"/>
    </inertial>
    <visual>
      <origin rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.03"/></geometry>
      <material name="tyre_black"/>
    </visual>
    <collision>
      <origin rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.03"/></geometry>
    </collision>
  </link>
  <joint name="wheel_left_joint" type="continuous">
    <parent link="base"/>
    <child link="wheel_left"/>
    <origin xyz="0 0.15 0"/>
    <axis xyz="0 1 0"/>
  </joint>

  <link name="wheel_right">
    <inertial>
      <mass value="0.5"/>
      <inertia ixx="0.00035" ixy="0" ixz="0" iyy="0.000625" iyz="0" izz="0.00035"/>
    </inertial>
    <visual>
      <origin rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.03"/></geometry>
      <material name="tyre_black"/>
    </visual>
    <collision>
      <origin rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.03"/></geometry>
    </collision>
  </link>
  <joint name="wheel_right_joint" type="continuous">
    <parent link="base"/>
    <child link="wheel_right"/>
    <origin xyz="0 -0.15 0"/>
    <axis xyz="0 1 0"/>
  </joint>

  <link name="caster">
    <inertial>
      <mass value="0.2"/>
      <inertia ixx="0.00005" ixy="0" ixz="0" iyy="0.00005" iyz="0" izz="0.00005"/>
    </inertial>
    <visual>
      <geometry><sphere radius="0.025"/></geometry>
      <material name="caster_grey"/>
    </visual>
    <collision>
      <geometry><sphere radius="0.025"/></geometry>
    </collision>
  </link>
  <joint name="caster_joint" type="fixed">
    <parent link="base"/>
    <child link="caster"/>
    <origin xyz="-0.13 0 -0.025"/>
  </joint>
</robot>
