<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <!-- The two planner actions and the IsPathValid service of Nav2's nav2_msgs (jazzy),
       defined field for field as Nav2 defines them, for an install of ROS 2 from the PyPI
       wheels, where nav2_msgs is not to be had. scripts/ros_env.sh builds it there; a system install takes the real nav2_msgs
       from its rosdep key and never builds this one (interfaces/COLCON_IGNORE). -->
  <name>nav2_msgs</name>
  <version>1.3.13</version>
  <description>
    ComputePathToPose, ComputePathThroughPoses and IsPathValid as Nav2 jazzy defines them
    (the subset of nav2_msgs that aco_planner serves).
  </description>
  <maintainer email="aco_planner@example.com">aco_planner developers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>builtin_interfaces</depend>
  <depend>geometry_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>action_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
