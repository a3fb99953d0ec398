<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>aco_planner</name>
  <version>0.2.0</version>
  <description>
    Collision-free 3D path planning with the fuzzy ant colony optimisation of
    "Robot Three Dimensional Space Path-planning Applying the Improved Ant Colony
    Optimization": a ROS-free core (gridded workspace, FCL collision world, Allowed sets,
    fuzzy Q, improved and conventional ACO, exact layered optimum) and an rclpy node.
  </description>
  <maintainer email="aco_planner@example.com">aco_planner developers</maintainer>
  <license>Apache-2.0</license>

  <!-- every import of the installed package has a rosdep key here (test/test_package.py);
       octomap-python has none: requirements-system.txt installs it with pip -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <!-- the Nav2 actions (ComputePathToPose, ComputePathThroughPoses); on the PyPI wheels,
       scripts/build_interfaces.sh builds their definitions, interfaces/nav2_msgs -->
  <exec_depend>nav2_msgs</exec_depend>
  <!-- a Nav2 goal's current pose from TF (optional: without it, the pose topics) -->
  <exec_depend>tf2_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <!-- a path's clearance: the k-d tree of the obstacles' cells -->
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python-fcl-pip</exec_depend>
  <!-- the evaluation commands: plots, bags -->
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <!-- the launch file, and RViz for its rviz:=true -->
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ros2launch</exec_depend>
  <exec_depend>rviz2</exec_depend>

  <test_depend>ament_flake8</test_depend>
  <!-- the bad-input cases (test/test_fuzz.py; reliability's bad-input figures) -->
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-networkx</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
