# nav_msgs/srv/GetPlan request: the paper's start (0, 10, 0) and goal (20, 8, 0) in map.
# tolerance [m]: when the goal is occupied, the nearest free grid point within it is used.
#   ros2 service call /aco_planner/make_plan nav_msgs/srv/GetPlan \
#     "$(cat msg_examples/get_plan_request.yaml)"
start:
  header: {frame_id: map}
  pose: {position: {x: 0.0, y: 10.0, z: 0.0}, orientation: {w: 1.0}}
goal:
  header: {frame_id: map}
  pose: {position: {x: 20.0, y: 8.0, z: 0.0}, orientation: {w: 1.0}}
tolerance: 0.0
