# geometry_msgs/msg/PoseStamped on goal_pose (what RViz's goal tool publishes): timer
# replanning plans to it from start_pose (or the start parameter) every replan_period.
#   ros2 topic pub --once /goal_pose geometry_msgs/msg/PoseStamped \
#     "$(cat msg_examples/goal_pose.yaml)"
header: {frame_id: map}
pose: {position: {x: 20.0, y: 8.0, z: 0.0}, orientation: {z: 0.7071068, w: 0.7071068}}
