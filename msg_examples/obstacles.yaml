# visualization_msgs/msg/MarkerArray: one marker of each type the node reads, in frame map.
# Poses and scales as RViz draws them: CUBE scale = edge lengths, SPHERE and CYLINDER scale
# = diameters (and the cylinder's height), *_LIST: one cube or sphere of `scale` per point.
#   ros2 topic pub --once --qos-durability transient_local --qos-reliability reliable \
#     /obstacles visualization_msgs/msg/MarkerArray "$(cat msg_examples/obstacles.yaml)"
markers:
  - header: {frame_id: map}
    ns: walls
    id: 0
    type: 1            # CUBE
    action: 0          # ADD
    pose: {position: {x: 5.0, y: 10.0, z: 10.0}, orientation: {z: 0.3826834, w: 0.9238795}}
    scale: {x: 1.0, y: 6.0, z: 6.0}
  - header: {frame_id: map}
    ns: balls
    id: 1
    type: 2            # SPHERE
    action: 0
    pose: {position: {x: 10.0, y: 10.0, z: 10.0}, orientation: {w: 1.0}}
    scale: {x: 4.0, y: 4.0, z: 4.0}
  - header: {frame_id: map}
    ns: posts
    id: 2
    type: 3            # CYLINDER
    action: 0
    pose: {position: {x: 15.0, y: 10.0, z: 10.0}, orientation: {w: 1.0}}
    scale: {x: 3.0, y: 3.0, z: 8.0}
  - header: {frame_id: map}
    ns: cells
    id: 3
    type: 6            # CUBE_LIST, as octomap_server's occupied_cells_vis_array
    action: 0
    pose: {orientation: {w: 1.0}}
    scale: {x: 1.0, y: 1.0, z: 1.0}
    points: [{x: 12.5, y: 10.0, z: 10.0}, {x: 12.5, y: 11.0, z: 10.0}, {x: 12.5, y: 9.0, z: 10.0}]
  - header: {frame_id: map}
    ns: balls
    id: 4
    type: 7            # SPHERE_LIST
    action: 0
    pose: {orientation: {w: 1.0}}
    scale: {x: 1.0, y: 1.0, z: 1.0}
    points: [{x: 17.5, y: 10.0, z: 13.0}, {x: 17.5, y: 10.0, z: 7.0}]
