# The simulated robot. The paper does not give its limits; these are chosen for a small indoor
# differential-drive base a little faster than a TurtleBot3 (docs/design.md, "robot").
name: sim
radius: 0.2            # [m] circular footprint
v_min: -0.2            # [m/s] slow reverse, so a robot facing a wall can back off
v_max: 0.8             # [m/s]
w_max: 2.0             # [rad/s]
a_max: 1.5             # [m/s^2]
alpha_max: 4.0         # [rad/s^2]
lidar_beams: 1080      # paper: 1080 beams, 360 deg, 0.3-6 m
lidar_range_min: 0.3   # [m]
lidar_range_max: 6.0   # [m]
lidar_angle_min: -3.141592653589793
description: zenav's simulated robot (the paper's 1080-beam lidar)
