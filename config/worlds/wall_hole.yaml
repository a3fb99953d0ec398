# A thin wall at x = 3 with one square hole around (y, z) = (5, 5); start and goal in the
# opposite corner.  Every path passes the hole point (3, 5, 5); with max_lateral_step 2 the
# layered optimum is 2 * (2 sqrt(3) + 3) = 12.9282 m.
frame_id: map
bounds: {min: [0.0, 0.0, 0.0], max: [6.0, 6.0, 6.0]}
resolution: 1.0
robot_radius: 0.0
start: [0.0, 1.0, 1.0]
goal: [6.0, 1.0, 1.0]
obstacles:
  - {type: box, center: [3.0, 2.2, 3.0], size: [0.2, 4.4, 6.4]}   # y < 4.4
  - {type: box, center: [3.0, 6.0, 3.0], size: [0.2, 0.8, 6.4]}   # y > 5.6
  - {type: box, center: [3.0, 5.0, 2.2], size: [0.2, 1.2, 4.4]}   # z < 4.4
  - {type: box, center: [3.0, 5.0, 6.0], size: [0.2, 1.2, 0.8]}   # z > 5.6
