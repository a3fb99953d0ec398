# No obstacles: the path is the straight line from start to goal.
frame_id: map
bounds: {min: [0.0, 0.0, 0.0], max: [6.0, 4.0, 4.0]}
resolution: 1.0
robot_radius: 0.0
start: [0.0, 2.0, 2.0]
goal: [6.0, 2.0, 2.0]
obstacles: []
