name: site30
description: '30 x 30 m open test site (paper''s dynamic test): a few cones and crates, start and goal
  more than 10 m apart, pedestrians walking back and forth across the robot''s start-goal line. Run with
  0 / 5 / 10 / 15 pedestrians.'
bounds: [0, 0, 30, 30]
wall_thickness: 0.2
walls:
- - [0, 0]
  - [30, 0]
  - [30, 30]
  - [0, 30]
  - [0, 0]
boxes:
- center: [8, 22]
  size: [1.2, 1.2]
  yaw: 0.4
- center: [22, 8]
  size: [1.2, 1.2]
  yaw: -0.3
cylinders:
- center: [15, 5]
  radius: 0.3
- center: [5, 15]
  radius: 0.3
- center: [25, 25]
  radius: 0.3
- center: [26, 14]
  radius: 0.3
pedestrians: {count: 15, speed: 0.8, radius: 0.25, mode: cross}
tasks:
- start_region: [3, 3, 12, 27]
  goal_region: [18, 3, 27, 27]
  min_distance: 10
