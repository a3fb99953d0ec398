# sensor_msgs/msg/PointCloud2: nine occupied 1 m cells, a 3 x 3 wall piece at x = 10 around
# (y, z) = (10, 10), in the layout of octomap_server's octomap_point_cloud_centers (float32
# x, y, z, little-endian, 12 bytes a point).  data is the raw bytes.
#   ros2 topic pub --once --qos-durability transient_local --qos-reliability reliable \
#     /occupied_cells sensor_msgs/msg/PointCloud2 "$(cat msg_examples/occupied_cells.yaml)"
header: {frame_id: map}
height: 1
width: 9
fields:
  - {name: x, offset: 0, datatype: 7, count: 1}
  - {name: y, offset: 4, datatype: 7, count: 1}
  - {name: z, offset: 8, datatype: 7, count: 1}
is_bigendian: false
point_step: 12
row_step: 108
is_dense: true
data: [0, 0, 32, 65, 0, 0, 16, 65, 0, 0, 16, 65, 0, 0, 32, 65, 0, 0, 32, 65, 0, 0, 16, 65, 0, 0, 32, 65,
  0, 0, 48, 65, 0, 0, 16, 65, 0, 0, 32, 65, 0, 0, 16, 65, 0, 0, 32, 65, 0, 0, 32, 65, 0, 0, 32, 65,
  0, 0, 32, 65, 0, 0, 32, 65, 0, 0, 48, 65, 0, 0, 32, 65, 0, 0, 32, 65, 0, 0, 16, 65, 0, 0, 48, 65,
  0, 0, 32, 65, 0, 0, 32, 65, 0, 0, 48, 65, 0, 0, 32, 65, 0, 0, 48, 65, 0, 0, 48, 65]
