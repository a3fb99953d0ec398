<?xml version="1.0"?>
<!--
  ros2 launch aco_planner aco_planner.launch.xml [params_file:=FILE] [world_file:=NAME|FILE]
      [managed:=true|false] [rviz:=true]
  The planner node with its parameters file.  world_file, when given, overrides the file's
  world (a bundled name such as paper_terrain, a world or map file's path, or "''" for no
  world until the world topics deliver one); managed, when given, overrides the file's
  managed (true: a lifecycle node that waits for configure and activate, from
  `ros2 lifecycle set` or a lifecycle manager); by default the parameters file's own values
  stand.  rviz:=true also starts RViz with the bundled display; it is started first, so that
  a missing rviz2 stops the launch before the planner is running.
-->
<launch>
  <arg name="params_file" default="$(find-pkg-share aco_planner)/config/aco_planner.yaml"
       description="ROS parameters file of the node"/>
  <arg name="world_file" default="from_params_file"
       description="world file (bundled name or path; &quot;''&quot;: wait for the world topics);
                    default: the parameters file's world_file"/>
  <arg name="managed" default="from_params_file"
       description="true: a managed (lifecycle) node, false: it activates itself;
                    default: the parameters file's managed"/>
  <arg name="rviz" default="false" description="also start RViz with the bundled display"/>
  <node pkg="rviz2" exec="rviz2" name="rviz2" if="$(var rviz)"
        args="-d $(find-pkg-share aco_planner)/rviz/aco_planner.rviz"/>
  <!-- one planner node: a parameter is set from its argument only when that is given -->
  <group if="$(equals $(var managed) from_params_file)">
    <node pkg="aco_planner" exec="aco_planner_node" name="aco_planner" output="screen"
          if="$(equals $(var world_file) from_params_file)">
      <param from="$(var params_file)"/>
    </node>
    <node pkg="aco_planner" exec="aco_planner_node" name="aco_planner" output="screen"
          if="$(not-equals $(var world_file) from_params_file)">
      <param from="$(var params_file)"/>
      <param name="world_file" value="$(var world_file)"/>
    </node>
  </group>
  <group if="$(not-equals $(var managed) from_params_file)">
    <node pkg="aco_planner" exec="aco_planner_node" name="aco_planner" output="screen"
          if="$(equals $(var world_file) from_params_file)">
      <param from="$(var params_file)"/>
      <param name="managed" value="$(var managed)"/>
    </node>
    <node pkg="aco_planner" exec="aco_planner_node" name="aco_planner" output="screen"
          if="$(not-equals $(var world_file) from_params_file)">
      <param from="$(var params_file)"/>
      <param name="world_file" value="$(var world_file)"/>
      <param name="managed" value="$(var managed)"/>
    </node>
  </group>
</launch>
