# visualization_msgs/msg/MarkerArray: DELETE the sphere of obstacles.yaml (ns balls, id 1).
#   ros2 topic pub --once --qos-durability transient_local --qos-reliability reliable \
#     /obstacles visualization_msgs/msg/MarkerArray "$(cat msg_examples/obstacles_delete.yaml)"
markers:
  - header: {frame_id: map}
    ns: balls
    id: 1
    action: 2          # DELETE
