name: home2
description: >
  Home with a local-minimum area (paper's home-2): the goal lies in a bedroom whose door faces
  away from the start, so heading straight for it drives the robot into the bedroom's back wall,
  a U-shaped trap; the way in goes around the room to the door on its far side.
bounds: [0, 0, 16, 12]
wall_thickness: 0.1
walls:
  - [[0, 0], [16, 0], [16, 12], [0, 12], [0, 0]]
  - [[8, 2], [8, 10]]               # bedroom west wall (faces the start)
  - [[8, 10], [13, 10]]             # bedroom north wall
  - [[8, 2], [13, 2]]               # bedroom south wall
  - [[13, 2], [13, 5.3]]            # bedroom east wall, door at y 5.3..6.7 facing east
  - [[13, 6.7], [13, 10]]
boxes:
  - {center: [2.5, 2.0], size: [2.0, 0.9], yaw: 0}       # sofa
  - {center: [4.5, 9.5], size: [1.6, 1.0], yaw: 0}       # table
  - {center: [10.5, 8.8], size: [2.0, 1.4], yaw: 0}      # bed
  - {center: [14.8, 1.0], size: [1.8, 0.6], yaw: 0}      # shelf
cylinders:
  - {center: [5.5, 5.0], radius: 0.3}
  - {center: [14.5, 10.8], radius: 0.3}
pedestrians: {count: 0, speed: 0.8, radius: 0.25}
tasks:
  - {start: [2.0, 6.0, 0.0], goal: [10.5, 6.0]}
  - {start: [1.5, 4.0, 0.0], goal: [10.0, 4.0]}
  - {start: [3.0, 8.0, 0.0], goal: [11.0, 6.5]}
  - {start_region: [0.5, 3.0, 6.5, 9.0], goal_region: [8.6, 2.6, 12.4, 7.6], min_distance: 4}
