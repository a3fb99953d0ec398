# geometry_msgs/msg/PoseStamped on start_pose: the start of timer replanning.
#   ros2 topic pub --once /start_pose geometry_msgs/msg/PoseStamped \
#     "$(cat msg_examples/start_pose.yaml)"
header: {frame_id: map}
pose: {position: {x: 0.0, y: 10.0, z: 0.0}, orientation: {w: 1.0}}
