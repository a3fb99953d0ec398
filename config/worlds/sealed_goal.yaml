# The goal is free but enclosed by a closed shell of six thin boxes: no path exists.
frame_id: map
bounds: {min: [0.0, 0.0, 0.0], max: [8.0, 8.0, 8.0]}
resolution: 1.0
robot_radius: 0.0
start: [0.0, 4.0, 4.0]
goal: [6.0, 4.0, 4.0]
obstacles:
  - {type: box, center: [4.5, 4.0, 4.0], size: [0.2, 3.2, 3.2]}
  - {type: box, center: [7.5, 4.0, 4.0], size: [0.2, 3.2, 3.2]}
  - {type: box, center: [6.0, 2.5, 4.0], size: [3.2, 0.2, 3.2]}
  - {type: box, center: [6.0, 5.5, 4.0], size: [3.2, 0.2, 3.2]}
  - {type: box, center: [6.0, 4.0, 2.5], size: [3.2, 3.2, 0.2]}
  - {type: box, center: [6.0, 4.0, 5.5], size: [3.2, 3.2, 0.2]}
