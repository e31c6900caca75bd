name: office_maze
description: >
  Office maze, harder than the paper's office-2 (beyond the paper; until 2026-12-18 our office2): from the lobby the only way
  north is a serpentine of 1.2 m corridors (east along the lobby, west along corridor 1, up a
  shaft, east along corridor 2) into the north office; an office block with one door off
  corridor 2 is a dead end.
bounds: [0, 0, 24, 16]
wall_thickness: 0.12
walls:
  - [[0, 0], [24, 0], [24, 16], [0, 16], [0, 0]]
  - [[0, 4], [22.6, 4]]             # lobby (y 0..4) | corridor 1; opening x 22.6..24
  - [[1.2, 5.2], [24, 5.2]]         # corridor 1 (y 4..5.2) | office block
  - [[1.2, 5.2], [1.2, 9]]          # shaft (x 0..1.2, y 5.2..9) | office block
  - [[1.2, 9], [18, 9]]             # office block | corridor 2 (y 9..10.2), door x 18..19.2
  - [[19.2, 9], [24, 9]]
  - [[0, 10.2], [22.6, 10.2]]       # corridor 2 | north office; opening x 22.6..24
boxes:
  - {center: [6, 2], size: [2.4, 1.2], yaw: 0}
  - {center: [12, 1.6], size: [2.4, 1.2], yaw: 0}
  - {center: [17, 2.2], size: [2.4, 1.2], yaw: 0}
  - {center: [6, 7], size: [3.0, 1.6], yaw: 0}
  - {center: [12, 7], size: [3.0, 1.6], yaw: 0}
  - {center: [21.5, 7], size: [2.0, 1.6], yaw: 0}
  - {center: [8, 13], size: [4.0, 1.6], yaw: 0}
  - {center: [15, 13], size: [4.0, 1.6], yaw: 0}
  - {center: [20, 14.8], size: [2.0, 1.0], yaw: 0}
cylinders:
  - {center: [3, 1.2], radius: 0.3}
  - {center: [20.5, 1.0], radius: 0.3}
  - {center: [4, 11.5], radius: 0.3}
pedestrians: {count: 0, speed: 0.8, radius: 0.25}
tasks:
  - {start: [2.0, 2.0, 0.0], goal: [2.0, 14.0]}
  - {start: [2.0, 2.0, 0.0], goal: [12.0, 9.6]}
  - {start: [20.0, 3.0, 3.14], goal: [10.0, 7.0]}
  - {start: [12.0, 4.6, 3.14], goal: [4.0, 13.5]}
