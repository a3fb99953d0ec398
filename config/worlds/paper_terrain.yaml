# Stand-in for the paper's Figure 1 (not public): a 20 m cube over Gaussian-peak terrain.
# Start (0,10,0) and goal (20,8,0) lie on the ground, as in the paper's section 5.
frame_id: map
bounds: {min: [0.0, 0.0, 0.0], max: [20.0, 20.0, 20.0]}
resolution: 1.0
robot_radius: 0.0
start: [0.0, 10.0, 0.0]
goal: [20.0, 8.0, 0.0]
obstacles:
  - type: terrain
    floor: 0.5
    peaks:
      - {center: [5.0, 10.0], height: 6.0, sigma: 2.0}
      - {center: [10.0, 7.0], height: 7.0, sigma: 2.5}
      - {center: [10.0, 13.0], height: 7.0, sigma: 2.5}
      - {center: [15.0, 9.0], height: 6.0, sigma: 2.0}
      - {center: [4.0, 4.0], height: 4.0, sigma: 2.0}
      - {center: [16.0, 16.0], height: 5.0, sigma: 2.0}
      - {center: [8.0, 17.0], height: 4.0, sigma: 2.0}
      - {center: [13.0, 3.0], height: 4.0, sigma: 2.0}
