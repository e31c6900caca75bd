# zenav bench safety (zenav/bench.py: SafetyBenchConfig)
scenario: site30        # open site: every pedestrian of the crowd is in view
robot_xy: [15.0, 15.0]  # [m] the robot stands here
pedestrians: 23         # the issue's target: 23 tracked objects
crowd_inner: 1.0        # [m] the crowd walks between these distances from the robot
crowd_radius: 5.5       # [m]
speed: [0.5, 1.2]       # [m/s]
steps: 300              # timed scans
warmup: 20
command: [0.6, 0.2]     # (v [m/s], w [rad/s]) filtered at each scan
seed: 0
passes: 5               # the scans run this often through a fresh filter; a scan's time: its median
