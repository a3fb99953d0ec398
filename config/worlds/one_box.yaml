# One 2 m cube across the straight line.  With max_lateral_step 2 the layered optimum steps
# one cell aside on each of two planes, passes the box at 2 cells offset and comes back:
# 4 + 4 * sqrt(2) = 9.6569 m.
frame_id: map
bounds: {min: [0.0, 0.0, 0.0], max: [8.0, 6.0, 6.0]}
resolution: 1.0
robot_radius: 0.0
start: [0.0, 3.0, 3.0]
goal: [8.0, 3.0, 3.0]
obstacles:
  - {type: box, center: [4.0, 3.0, 3.0], size: [2.0, 2.0, 2.0]}
