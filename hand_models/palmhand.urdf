<?xml version="1.0"?>
<!--
  palmhand: human-scale 20-DoF five-finger hand for palmgrasp.
  Palm frame H (= link `palm`): origin at the palm box centre; +x wrist -> finger bases
  (along the middle finger); +z palmar normal (out of the inner face); +y = z x x, thumb side.
  Phalanx link frames: origin at the proximal joint, +x along the phalanx, +z toward the
  side the finger curls to; flexion axes are -y so positive angles close the hand.
  Thumb: thumb_knuckle's x points 45 deg between +x and +y (tilted to +z); its z (the cmc_abd
  axis) is the thumb's curl direction (toward the fingers, tilted off the palm), so cmc_abd > 0
  lifts the thumb toward +z into opposition and its flexion curls it over the palm.
  Capsules span [0, link length] along +x (Drake capsules lie along z: rotated by pitch pi/2).
  Joint order in this file is the hand model's joint order. PD gains: drake:controller_gains.
-->
<robot name="palmhand" xmlns:drake="http://drake.mit.edu">
  <link name="palm">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="2.616667e-04" ixy="0.000000e+00" ixz="0.000000e+00" iyy="2.908333e-04" iyz="0.000000e+00" izz="5.108333e-04"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.09 0.085 0.025"/></geometry>
      <material name="palm_grey"><color rgba="0.55 0.55 0.6 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.09 0.085 0.025"/></geometry>
    </collision>
  </link>
  <link name="thumb_knuckle">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-08" ixy="0" ixz="0" iyy="1e-08" iyz="0" izz="1e-08"/>
    </inertial>
  </link>
  <link name="thumb_proximal">
    <inertial>
      <origin xyz="0.0225 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="2.789425e-06" ixy="0.000000e+00" ixz="0.000000e+00" iyy="7.633673e-06" iyz="0.000000e+00" izz="7.633673e-06"/>
    </inertial>
    <visual>
      <origin xyz="0.0225 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.011" length="0.023"/></geometry>
      <material name="proximal_skin"><color rgba="0.93 0.76 0.62 1"/></material>
    </visual>
    <collision>
      <origin xyz="0.0225 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.011" length="0.023"/></geometry>
    </collision>
  </link>
  <link name="thumb_middle">
    <inertial>
      <origin xyz="0.0175 0 0" rpy="0 0 0"/>
      <mass value="0.04"/>
      <inertia ixx="2.163422e-06" ixy="0.000000e+00" ixz="0.000000e+00" iyy="3.892578e-06" iyz="0.000000e+00" izz="3.892578e-06"/>
    </inertial>
    <visual>
      <origin xyz="0.0175 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.011" length="0.013"/></geometry>
      <material name="middle_skin"><color rgba="0.88 0.68 0.55 1"/></material>
    </visual>
    <collision>
      <origin xyz="0.0175 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.011" length="0.013"/></geometry>
    </collision>
  </link>
  <link name="thumb_distal">
    <inertial>
      <origin xyz="0.014 0 0" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="1.557387e-06" ixy="0.000000e+00" ixz="0.000000e+00" iyy="2.038597e-06" iyz="0.000000e+00" izz="2.038597e-06"/>
    </inertial>
    <visual>
      <origin xyz="0.014 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.011" length="0.006"/></geometry>
      <material name="distal_skin"><color rgba="0.80 0.55 0.45 1"/></material>
    </visual>
    <collision>
      <origin xyz="0.014 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.011" length="0.006"/></geometry>
    </collision>
  </link>
  <link name="index_knuckle">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-08" ixy="0" ixz="0" iyy="1e-08" iyz="0" izz="1e-08"/>
    </inertial>
  </link>
  <link name="index_proximal">
    <inertial>
      <origin xyz="0.0225 0 0" rpy="0 0 0"/>
      <mass value="0.04"/>
      <inertia ixx="1.860870e-06" ixy="0.000000e+00" ixz="0.000000e+00" iyy="6.045652e-06" iyz="0.000000e+00" izz="6.045652e-06"/>
    </inertial>
    <visual>
      <origin xyz="0.0225 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.01" length="0.025"/></geometry>
      <material name="proximal_skin"><color rgba="0.93 0.76 0.62 1"/></material>
    </visual>
    <collision>
      <origin xyz="0.0225 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.01" length="0.025"/></geometry>
    </collision>
  </link>
  <link name="index_middle">
    <inertial>
      <origin xyz="0.0135 0 0" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="1.303279e-06" ixy="0.000000e+00" ixz="0.000000e+00" iyy="1.844631e-06" iyz="0.000000e+00" izz="1.844631e-06"/>
    </inertial>
    <visual>
      <origin xyz="0.0135 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.01" length="0.007"/></geometry>
      <material name="middle_skin"><color rgba="0.88 0.68 0.55 1"/></material>
    </visual>
    <collision>
      <origin xyz="0.0135 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.01" length="0.007"/></geometry>
    </collision>
  </link>
  <link name="index_distal">
    <inertial>
      <origin xyz="0.011 0 0" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="8.260870e-07" ixy="0.000000e+00" ixz="0.000000e+00" iyy="9.095652e-07" iyz="0.000000e+00" izz="9.095652e-07"/>
    </inertial>
    <visual>
      <origin xyz="0.011 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.01" length="0.002"/></geometry>
      <material name="distal_skin"><color rgba="0.80 0.55 0.45 1"/></material>
    </visual>
    <collision>
      <origin xyz="0.011 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.01" length="0.002"/></geometry>
    </collision>
  </link>
  <link name="middle_knuckle">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-08" ixy="0" ixz="0" iyy="1e-08" iyz="0" izz="1e-08"/>
    </inertial>
  </link>
  <link name="middle_proximal">
    <inertial>
      <origin xyz="0.024 0 0" rpy="0 0 0"/>
      <mass value="0.045"/>
      <inertia ixx="2.104839e-06" ixy="0.000000e+00" ixz="0.000000e+00" iyy="7.703710e-06" iyz="0.000000e+00" izz="7.703710e-06"/>
    </inertial>
    <visual>
      <origin xyz="0.024 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.01" length="0.028"/></geometry>
      <material name="proximal_skin"><color rgba="0.93 0.76 0.62 1"/></material>
    </visual>
    <collision>
      <origin xyz="0.024 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.01" length="0.028"/></geometry>
    </collision>
  </link>
  <link name="middle_middle">
    <inertial>
      <origin xyz="0.015 0 0" rpy="0 0 0"/>
      <mass value="0.032"/>
      <inertia ixx="1.417143e-06" ixy="0.000000e+00" ixz="0.000000e+00" iyy="2.331429e-06" iyz="0.000000e+00" izz="2.331429e-06"/>
    </inertial>
    <visual>
      <origin xyz="0.015 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.01" length="0.01"/></geometry>
      <material name="middle_skin"><color rgba="0.88 0.68 0.55 1"/></material>
    </visual>
    <collision>
      <origin xyz="0.015 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.01" length="0.01"/></geometry>
    </collision>
  </link>
  <link name="middle_distal">
    <inertial>
      <origin xyz="0.012 0 0" rpy="0 0 0"/>
      <mass value="0.022"/>
      <inertia ixx="9.307692e-07" ixy="0.000000e+00" ixz="0.000000e+00" iyy="1.132154e-06" iyz="0.000000e+00" izz="1.132154e-06"/>
    </inertial>
    <visual>
      <origin xyz="0.012 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.01" length="0.004"/></geometry>
      <material name="distal_skin"><color rgba="0.80 0.55 0.45 1"/></material>
    </visual>
    <collision>
      <origin xyz="0.012 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.01" length="0.004"/></geometry>
    </collision>
  </link>
  <link name="ring_knuckle">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-08" ixy="0" ixz="0" iyy="1e-08" iyz="0" izz="1e-08"/>
    </inertial>
  </link>
  <link name="ring_proximal">
    <inertial>
      <origin xyz="0.023 0 0" rpy="0 0 0"/>
      <mass value="0.04"/>
      <inertia ixx="1.689723e-06" ixy="0.000000e+00" ixz="0.000000e+00" iyy="6.285962e-06" iyz="0.000000e+00" izz="6.285962e-06"/>
    </inertial>
    <visual>
      <origin xyz="0.023 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.0095" length="0.027"/></geometry>
      <material name="proximal_skin"><color rgba="0.93 0.76 0.62 1"/></material>
    </visual>
    <collision>
      <origin xyz="0.023 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.0095" length="0.027"/></geometry>
    </collision>
  </link>
  <link name="ring_middle">
    <inertial>
      <origin xyz="0.014 0 0" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="1.195465e-06" ixy="0.000000e+00" ixz="0.000000e+00" iyy="1.915898e-06" iyz="0.000000e+00" izz="1.915898e-06"/>
    </inertial>
    <visual>
      <origin xyz="0.014 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.0095" length="0.009"/></geometry>
      <material name="middle_skin"><color rgba="0.88 0.68 0.55 1"/></material>
    </visual>
    <collision>
      <origin xyz="0.014 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.0095" length="0.009"/></geometry>
    </collision>
  </link>
  <link name="ring_distal">
    <inertial>
      <origin xyz="0.011 0 0" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="7.565638e-07" ixy="0.000000e+00" ixz="0.000000e+00" iyy="8.822287e-07" iyz="0.000000e+00" izz="8.822287e-07"/>
    </inertial>
    <visual>
      <origin xyz="0.011 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.0095" length="0.003"/></geometry>
      <material name="distal_skin"><color rgba="0.80 0.55 0.45 1"/></material>
    </visual>
    <collision>
      <origin xyz="0.011 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.0095" length="0.003"/></geometry>
    </collision>
  </link>
  <link name="little_knuckle">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-08" ixy="0" ixz="0" iyy="1e-08" iyz="0" izz="1e-08"/>
    </inertial>
  </link>
  <link name="little_proximal">
    <inertial>
      <origin xyz="0.018 0 0" rpy="0 0 0"/>
      <mass value="0.032"/>
      <inertia ixx="1.192320e-06" ixy="0.000000e+00" ixz="0.000000e+00" iyy="3.136320e-06" iyz="0.000000e+00" izz="3.136320e-06"/>
    </inertial>
    <visual>
      <origin xyz="0.018 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.009" length="0.018"/></geometry>
      <material name="proximal_skin"><color rgba="0.93 0.76 0.62 1"/></material>
    </visual>
    <collision>
      <origin xyz="0.018 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.009" length="0.018"/></geometry>
    </collision>
  </link>
  <link name="little_middle">
    <inertial>
      <origin xyz="0.011 0 0" rpy="0 0 0"/>
      <mass value="0.024"/>
      <inertia ixx="8.262000e-07" ixy="0.000000e+00" ixz="0.000000e+00" iyy="1.027700e-06" iyz="0.000000e+00" izz="1.027700e-06"/>
    </inertial>
    <visual>
      <origin xyz="0.011 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.009" length="0.004"/></geometry>
      <material name="middle_skin"><color rgba="0.88 0.68 0.55 1"/></material>
    </visual>
    <collision>
      <origin xyz="0.011 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.009" length="0.004"/></geometry>
    </collision>
  </link>
  <link name="little_distal">
    <inertial>
      <origin xyz="0.0095 0 0" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="6.604615e-07" ixy="0.000000e+00" ixz="0.000000e+00" iyy="6.963590e-07" iyz="0.000000e+00" izz="6.963590e-07"/>
    </inertial>
    <visual>
      <origin xyz="0.0095 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.009" length="0.001"/></geometry>
      <material name="distal_skin"><color rgba="0.80 0.55 0.45 1"/></material>
    </visual>
    <collision>
      <origin xyz="0.0095 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.009" length="0.001"/></geometry>
    </collision>
  </link>
  <joint name="thumb_cmc_abd" type="revolute">
    <parent link="palm"/>
    <child link="thumb_knuckle"/>
    <origin xyz="-0.03 0.05 0" rpy="1.030376827 -0.1749690457 0.7853981634"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="1.2" effort="1.2" velocity="6"/>
    <dynamics damping="0.02" friction="0"/>
  </joint>
  <joint name="thumb_cmc_flex" type="revolute">
    <parent link="thumb_knuckle"/>
    <child link="thumb_proximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.2" upper="1.2" effort="1.2" velocity="6"/>
    <dynamics damping="0.02" friction="0"/>
  </joint>
  <joint name="thumb_mcp" type="revolute">
    <parent link="thumb_proximal"/>
    <child link="thumb_middle"/>
    <origin xyz="0.045 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="1.2" effort="1" velocity="6"/>
    <dynamics damping="0.02" friction="0"/>
  </joint>
  <joint name="thumb_ip" type="revolute">
    <parent link="thumb_middle"/>
    <child link="thumb_distal"/>
    <origin xyz="0.035 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="1.4" effort="0.8" velocity="6"/>
    <dynamics damping="0.02" friction="0"/>
  </joint>
  <joint name="index_mcp_abd" type="revolute">
    <parent link="palm"/>
    <child link="index_knuckle"/>
    <origin xyz="0.046 0.0315 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.35" upper="0.35" effort="0.6" velocity="6"/>
    <dynamics damping="0.02" friction="0"/>
  </joint>
  <joint name="index_mcp_flex" type="revolute">
    <parent link="index_knuckle"/>
    <child link="index_proximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.1" upper="1.6" effort="1" velocity="6"/>
    <dynamics damping="0.02" friction="0"/>
  </joint>
  <joint name="index_pip" type="revolute">
    <parent link="index_proximal"/>
    <child link="index_middle"/>
    <origin xyz="0.045 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="1.75" effort="0.8" velocity="6"/>
    <dynamics damping="0.02" friction="0"/>
  </joint>
  <joint name="index_dip" type="revolute">
    <parent link="index_middle"/>
    <child link="index_distal"/>
    <origin xyz="0.027 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="1.4" effort="0.6" velocity="6"/>
    <dynamics damping="0.02" friction="0"/>
  </joint>
  <joint name="middle_mcp_abd" type="revolute">
    <parent link="palm"/>
    <child link="middle_knuckle"/>
    <origin xyz="0.047 0.0105 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.35" upper="0.35" effort="0.6" velocity="6"/>
    <dynamics damping="0.02" friction="0"/>
  </joint>
  <joint name="middle_mcp_flex" type="revolute">
    <parent link="middle_knuckle"/>
    <child link="middle_proximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.1" upper="1.6" effort="1" velocity="6"/>
    <dynamics damping="0.02" friction="0"/>
  </joint>
  <joint name="middle_pip" type="revolute">
    <parent link="middle_proximal"/>
    <child link="middle_middle"/>
    <origin xyz="0.048 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="1.75" effort="0.8" velocity="6"/>
    <dynamics damping="0.02" friction="0"/>
  </joint>
  <joint name="middle_dip" type="revolute">
    <parent link="middle_middle"/>
    <child link="middle_distal"/>
    <origin xyz="0.03 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="1.4" effort="0.6" velocity="6"/>
    <dynamics damping="0.02" friction="0"/>
  </joint>
  <joint name="ring_mcp_abd" type="revolute">
    <parent link="palm"/>
    <child link="ring_knuckle"/>
    <origin xyz="0.046 -0.0105 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.35" upper="0.35" effort="0.6" velocity="6"/>
    <dynamics damping="0.02" friction="0"/>
  </joint>
  <joint name="ring_mcp_flex" type="revolute">
    <parent link="ring_knuckle"/>
    <child link="ring_proximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.1" upper="1.6" effort="1" velocity="6"/>
    <dynamics damping="0.02" friction="0"/>
  </joint>
  <joint name="ring_pip" type="revolute">
    <parent link="ring_proximal"/>
    <child link="ring_middle"/>
    <origin xyz="0.046 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="1.75" effort="0.8" velocity="6"/>
    <dynamics damping="0.02" friction="0"/>
  </joint>
  <joint name="ring_dip" type="revolute">
    <parent link="ring_middle"/>
    <child link="ring_distal"/>
    <origin xyz="0.028 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="1.4" effort="0.6" velocity="6"/>
    <dynamics damping="0.02" friction="0"/>
  </joint>
  <joint name="little_mcp_abd" type="revolute">
    <parent link="palm"/>
    <child link="little_knuckle"/>
    <origin xyz="0.046 -0.0315 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.35" upper="0.35" effort="0.6" velocity="6"/>
    <dynamics damping="0.02" friction="0"/>
  </joint>
  <joint name="little_mcp_flex" type="revolute">
    <parent link="little_knuckle"/>
    <child link="little_proximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.1" upper="1.6" effort="1" velocity="6"/>
    <dynamics damping="0.02" friction="0"/>
  </joint>
  <joint name="little_pip" type="revolute">
    <parent link="little_proximal"/>
    <child link="little_middle"/>
    <origin xyz="0.036 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="1.75" effort="0.8" velocity="6"/>
    <dynamics damping="0.02" friction="0"/>
  </joint>
  <joint name="little_dip" type="revolute">
    <parent link="little_middle"/>
    <child link="little_distal"/>
    <origin xyz="0.022 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="1.4" effort="0.6" velocity="6"/>
    <dynamics damping="0.02" friction="0"/>
  </joint>
  <transmission name="thumb_cmc_abd_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="thumb_cmc_abd"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="thumb_cmc_abd_actuator">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:controller_gains p="3" d="0.08"/>
    </actuator>
  </transmission>
  <transmission name="thumb_cmc_flex_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="thumb_cmc_flex"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="thumb_cmc_flex_actuator">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:controller_gains p="3" d="0.08"/>
    </actuator>
  </transmission>
  <transmission name="thumb_mcp_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="thumb_mcp"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="thumb_mcp_actuator">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:controller_gains p="2" d="0.05"/>
    </actuator>
  </transmission>
  <transmission name="thumb_ip_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="thumb_ip"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="thumb_ip_actuator">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:controller_gains p="2" d="0.05"/>
    </actuator>
  </transmission>
  <transmission name="index_mcp_abd_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="index_mcp_abd"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="index_mcp_abd_actuator">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:controller_gains p="2" d="0.05"/>
    </actuator>
  </transmission>
  <transmission name="index_mcp_flex_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="index_mcp_flex"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="index_mcp_flex_actuator">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:controller_gains p="2" d="0.05"/>
    </actuator>
  </transmission>
  <transmission name="index_pip_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="index_pip"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="index_pip_actuator">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:controller_gains p="2" d="0.05"/>
    </actuator>
  </transmission>
  <transmission name="index_dip_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="index_dip"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="index_dip_actuator">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:controller_gains p="2" d="0.05"/>
    </actuator>
  </transmission>
  <transmission name="middle_mcp_abd_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="middle_mcp_abd"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="middle_mcp_abd_actuator">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:controller_gains p="2" d="0.05"/>
    </actuator>
  </transmission>
  <transmission name="middle_mcp_flex_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="middle_mcp_flex"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="middle_mcp_flex_actuator">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:controller_gains p="2" d="0.05"/>
    </actuator>
  </transmission>
  <transmission name="middle_pip_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="middle_pip"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="middle_pip_actuator">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:controller_gains p="2" d="0.05"/>
    </actuator>
  </transmission>
  <transmission name="middle_dip_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="middle_dip"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="middle_dip_actuator">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:controller_gains p="2" d="0.05"/>
    </actuator>
  </transmission>
  <transmission name="ring_mcp_abd_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="ring_mcp_abd"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="ring_mcp_abd_actuator">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:controller_gains p="2" d="0.05"/>
    </actuator>
  </transmission>
  <transmission name="ring_mcp_flex_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="ring_mcp_flex"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="ring_mcp_flex_actuator">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:controller_gains p="2" d="0.05"/>
    </actuator>
  </transmission>
  <transmission name="ring_pip_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="ring_pip"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="ring_pip_actuator">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:controller_gains p="2" d="0.05"/>
    </actuator>
  </transmission>
  <transmission name="ring_dip_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="ring_dip"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="ring_dip_actuator">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:controller_gains p="2" d="0.05"/>
    </actuator>
  </transmission>
  <transmission name="little_mcp_abd_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="little_mcp_abd"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="little_mcp_abd_actuator">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:controller_gains p="2" d="0.05"/>
    </actuator>
  </transmission>
  <transmission name="little_mcp_flex_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="little_mcp_flex"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="little_mcp_flex_actuator">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:controller_gains p="2" d="0.05"/>
    </actuator>
  </transmission>
  <transmission name="little_pip_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="little_pip"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="little_pip_actuator">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:controller_gains p="2" d="0.05"/>
    </actuator>
  </transmission>
  <transmission name="little_dip_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="little_dip"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="little_dip_actuator">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:controller_gains p="2" d="0.05"/>
    </actuator>
  </transmission>
  <drake:collision_filter_group name="palmhand_all">
    <drake:member link="palm"/>
    <drake:member link="thumb_knuckle"/>
    <drake:member link="thumb_proximal"/>
    <drake:member link="thumb_middle"/>
    <drake:member link="thumb_distal"/>
    <drake:member link="index_knuckle"/>
    <drake:member link="index_proximal"/>
    <drake:member link="index_middle"/>
    <drake:member link="index_distal"/>
    <drake:member link="middle_knuckle"/>
    <drake:member link="middle_proximal"/>
    <drake:member link="middle_middle"/>
    <drake:member link="middle_distal"/>
    <drake:member link="ring_knuckle"/>
    <drake:member link="ring_proximal"/>
    <drake:member link="ring_middle"/>
    <drake:member link="ring_distal"/>
    <drake:member link="little_knuckle"/>
    <drake:member link="little_proximal"/>
    <drake:member link="little_middle"/>
    <drake:member link="little_distal"/>
    <drake:ignored_collision_filter_group name="palmhand_all"/>
  </drake:collision_filter_group>
</robot>
