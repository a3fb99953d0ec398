# Every obstacle type at once, with a robot radius: used by the collision tests.
frame_id: map
bounds: {min: [0.0, 0.0, 0.0], max: [12.0, 10.0, 8.0]}
resolution: 0.5
robot_radius: 0.25
start: [0.5, 5.0, 4.0]
goal: [11.5, 5.0, 4.0]
obstacles:
  - {type: box, center: [3.0, 5.0, 4.0], size: [1.0, 3.0, 2.0], rpy: [0.0, 0.0, 0.5]}
  - {type: sphere, center: [6.0, 3.0, 5.0], radius: 1.2}
  - {type: cylinder, center: [8.0, 6.0, 4.0], radius: 0.8, height: 5.0, rpy: [0.3, 0.2, 0.0]}
  - type: terrain
    floor: 0.5
    peaks:
      - {center: [6.0, 7.0], height: 3.0, sigma: 1.5}
      - {center: [9.5, 2.5], height: 2.0, sigma: 1.0}
  - type: voxels
    size: 0.5
    centers: [[10.0, 5.0, 4.0], [10.0, 5.5, 4.0], [10.0, 5.0, 4.5], [10.25, 4.5, 4.0]]
