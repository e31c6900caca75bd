# Generated layout, kept as data; edit freely.
name: restaurant
description: 'Restaurant (paper''s restaurant scene): a 16 x 12 m hall with square and round tables, a
  bar with stools, and 23 pedestrians walking between random points, each in sight of the one before.
  The pedestrians'' speed is set per run (0.5 / 0.8 / 1.2 m/s).'
bounds: [0, 0, 16, 12]
wall_thickness: 0.1
walls:
- - [0, 0]
  - [16, 0]
  - [16, 12]
  - [0, 12]
  - [0, 0]
- - [12.5, 12]
  - [12.5, 10]
- - [12.5, 2]
  - [12.5, 0]
boxes:
- center: [3.0, 2.5]
  size: [1.2, 0.8]
  yaw: 0
- center: [3.0, 8.5]
  size: [1.2, 0.8]
  yaw: 0
- center: [6.5, 5.5]
  size: [1.2, 0.8]
  yaw: 0
- center: [10.0, 2.5]
  size: [1.2, 0.8]
  yaw: 0
- center: [10.0, 8.5]
  size: [1.2, 0.8]
  yaw: 0
- center: [14.0, 6.0]
  size: [0.8, 5.0]
  yaw: 0
cylinders:
- center: [3.0, 5.5]
  radius: 0.5
- center: [6.5, 2.5]
  radius: 0.5
- center: [6.5, 8.5]
  radius: 0.5
- center: [10.0, 5.5]
  radius: 0.5
- center: [13.2, 4.0]
  radius: 0.2
- center: [13.2, 5.2]
  radius: 0.2
- center: [13.2, 6.4]
  radius: 0.2
- center: [13.2, 7.6]
  radius: 0.2
pedestrians: {count: 23, speed: 0.8, radius: 0.25, mode: random, in_sight: true}
tasks:
- start: [1.0, 1.0, 0.785]
  goal: [11.5, 11.0]
- start: [1.0, 11.0, -0.785]
  goal: [11.5, 1.0]
- start: [11.5, 6.0, 3.14]
  goal: [1.0, 6.0]
- start_region: [0.5, 0.5, 4.0, 11.5]
  goal_region: [8.5, 0.5, 12.0, 11.5]
  min_distance: 6
