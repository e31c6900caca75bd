name: home1
description: >
  Simple home (paper's home-1): living room and kitchen joined by a wide opening, a bedroom off
  the living room, sofa, table and chairs. Tasks run within the living room or through
  the wide opening, straight or gently bending.
bounds: [0, 0, 12, 9]
wall_thickness: 0.1
walls:
  - [[0, 0], [12, 0], [12, 9], [0, 9], [0, 0]]
  - [[7, 0], [7, 3.5]]             # living room | kitchen, wide opening 3.5..5.5
  - [[7, 5.5], [7, 9]]
  - [[0, 6], [2.5, 6]]             # bedroom wall with a 1.2 m door at 2.5..3.7
  - [[3.7, 6], [4.5, 6], [4.5, 9]]
boxes:
  - {center: [2.0, 1.2], size: [2.0, 0.9], yaw: 0}       # sofa
  - {center: [4.5, 3.2], size: [1.2, 0.8], yaw: 0}       # coffee table
  - {center: [9.5, 1.0], size: [4.0, 0.6], yaw: 0}       # kitchen counter
  - {center: [9.8, 7.2], size: [1.6, 1.0], yaw: 0.3}     # dining table
  - {center: [1.2, 8.0], size: [2.0, 1.4], yaw: 0}       # bed
cylinders:
  - {center: [8.6, 7.9], radius: 0.25}                   # chair
  - {center: [11.0, 6.4], radius: 0.25}                  # chair
  - {center: [6.0, 8.4], radius: 0.3}                    # plant
pedestrians: {count: 0, speed: 0.8, radius: 0.25}
tasks:                           # simple: straight or gently bending paths
  - {start: [1.0, 4.5, 0.0], goal: [10.5, 4.5]}
  - {start: [1.5, 2.5, 0.5], goal: [5.5, 5.0]}
  - {start: [8.0, 2.0, 1.57], goal: [8.5, 6.2]}
  - {start: [11.0, 4.0, 3.14], goal: [1.5, 4.8]}
  - {start_region: [0.5, 3.8, 3.0, 5.2], goal_region: [8.0, 3.8, 11.5, 5.2], min_distance: 5}
