<?xml version="1.0"?>
<!--
  ros2 launch aco_planner aco_planner.launch.xml [params_file:=FILE] [world_file:=NAME|FILE]
      [rviz:=true]
  The planner node with its parameters file; world_file overrides the file's world (a bundled
  name such as paper_terrain, a world YAML path, or '' to wait for the world topics).
-->
<launch>
  <arg name="params_file" default="$(find-pkg-share aco_planner)/config/aco_planner.yaml"
       description="ROS parameters file of the node"/>
  <arg name="world_file" default="paper_terrain"
       description="world YAML (bundled name or path); empty: wait for the world topics"/>
  <arg name="rviz" default="false" description="also start RViz with the bundled display"/>
  <node pkg="aco_planner" exec="aco_planner_node" name="aco_planner" output="screen">
    <param from="$(var params_file)"/>
    <param name="world_file" value="$(var world_file)"/>
  </node>
  <node pkg="rviz2" exec="rviz2" name="rviz2" if="$(var rviz)"
        args="-d $(find-pkg-share aco_planner)/rviz/aco_planner.rviz"/>
</launch>
