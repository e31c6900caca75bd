name: office2
description: >
  Office with narrow channels (paper's office-2): a lobby, an open-plan office whose desks stand
  in a grid with 1.1 m aisles, and a meeting room, separated by partitions with 1 m doors. The
  way to the goal runs roughly straight but zig-zags through the aisles and doors: the paper's
  low levels alone get there with contacts on the way (its CPO: SR 98, SRN 42, SPL 87), and its
  hierarchy with fewer.
bounds: [0, 0, 20, 14]
wall_thickness: 0.1
walls:
  - [[0, 0], [20, 0], [20, 14], [0, 14], [0, 0]]
  - [[6.5, 0], [6.5, 3.4]]          # partition lobby | open plan, doors y 3.4..4.4 and 9..10
  - [[6.5, 4.4], [6.5, 9.0]]
  - [[6.5, 10.0], [6.5, 14]]
  - [[13.5, 0], [13.5, 3.4]]        # partition open plan | meeting room, the same doors
  - [[13.5, 4.4], [13.5, 9.0]]
  - [[13.5, 10.0], [13.5, 14]]
boxes:                              # open-plan desks: columns x 7.6..9.4 and 10.5..12.3, aisles 1.1 m
  - {center: [8.5, 1.7], size: [1.8, 1.2], yaw: 0}
  - {center: [11.4, 1.7], size: [1.8, 1.2], yaw: 0}
  - {center: [8.5, 4.0], size: [1.8, 1.2], yaw: 0}
  - {center: [11.4, 4.0], size: [1.8, 1.2], yaw: 0}
  - {center: [8.5, 6.3], size: [1.8, 1.2], yaw: 0}
  - {center: [11.4, 6.3], size: [1.8, 1.2], yaw: 0}
  - {center: [8.5, 8.6], size: [1.8, 1.2], yaw: 0}
  - {center: [11.4, 8.6], size: [1.8, 1.2], yaw: 0}
  - {center: [8.5, 10.9], size: [1.8, 1.2], yaw: 0}
  - {center: [11.4, 10.9], size: [1.8, 1.2], yaw: 0}
  - {center: [3.5, 7.0], size: [1.4, 2.8], yaw: 0}        # reception desk
  - {center: [1.2, 0.6], size: [1.6, 0.6], yaw: 0}        # lobby bench
  - {center: [16.8, 7.0], size: [2.4, 1.2], yaw: 0}       # meeting table
  - {center: [19.4, 11.5], size: [0.6, 2.0], yaw: 0}      # cabinet
cylinders:
  - {center: [1.0, 9.5], radius: 0.3}                     # plant
  - {center: [5.2, 12.8], radius: 0.3}
  - {center: [15.3, 5.6], radius: 0.25}                   # chairs
  - {center: [18.3, 5.6], radius: 0.25}
  - {center: [15.3, 8.4], radius: 0.25}
  - {center: [18.3, 8.4], radius: 0.25}
pedestrians: {count: 0, speed: 0.8, radius: 0.25}
tasks:
  - {start: [2.0, 2.0, 0.0], goal: [17.5, 12.0]}
  - {start: [1.5, 12.0, 0.0], goal: [17.0, 2.5]}
  - {start: [2.5, 4.5, 0.0], goal: [16.8, 9.8]}
  - {start_region: [0.5, 0.5, 6.0, 13.5], goal_region: [14.0, 0.5, 19.5, 13.5], min_distance: 10}
