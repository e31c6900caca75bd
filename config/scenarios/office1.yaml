name: office1
description: >
  Simple office (paper's office-1): open-plan room with desk islands and two meeting rooms with
  wide doors. Straight or one-turn paths.
bounds: [0, 0, 20, 12]
wall_thickness: 0.1
walls:
  - [[0, 0], [20, 0], [20, 12], [0, 12], [0, 0]]
  - [[14, 12], [14, 8.6]]           # meeting room A (14..20 x 6..12), door 1.6 m at y 7..8.6 on x=14
  - [[14, 7.0], [14, 6], [16, 6]]
  - [[17.5, 6], [20, 6]]            # door between rooms at x 16..17.5
  - [[14, 0], [14, 3.5]]            # meeting room B (14..20 x 0..6), door 2.5 m at y 3.5..6
boxes:
  - {center: [4, 3], size: [3.2, 1.6], yaw: 0}
  - {center: [4, 8.5], size: [3.2, 1.6], yaw: 0}
  - {center: [9, 3], size: [3.2, 1.6], yaw: 0}
  - {center: [9, 8.5], size: [3.2, 1.6], yaw: 0}
  - {center: [17, 9.5], size: [2.4, 1.2], yaw: 0}
  - {center: [17.5, 2.5], size: [1.2, 2.4], yaw: 0}
cylinders:
  - {center: [6.5, 5.8], radius: 0.3}
  - {center: [12, 10.5], radius: 0.35}
pedestrians: {count: 0, speed: 0.8, radius: 0.25}
tasks:
  - {start: [1.5, 5.8, 0.0], goal: [12.5, 5.8]}
  - {start: [1.5, 1.0, 0.0], goal: [16.5, 7.8]}
  - {start: [11.0, 11.0, -1.57], goal: [16.0, 4.5]}
  - {start_region: [0.5, 0.5, 12.5, 11.5], goal_region: [0.5, 0.5, 12.5, 11.5], min_distance: 6}
