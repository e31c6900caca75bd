# ROBOTIS TurtleBot3 Burger: 138 x 178 mm base -> circumscribed radius 0.105 m; limits from
# ROBOTIS' specification (0.22 m/s, 2.84 rad/s) and accelerations from its Nav2 parameters.
name: turtlebot3_burger
radius: 0.105          # [m]
v_min: -0.22           # [m/s]
v_max: 0.22            # [m/s] (the paper caps the real robot here too)
w_max: 2.84            # [rad/s]
a_max: 2.5             # [m/s^2]
alpha_max: 3.2         # [rad/s^2]
lidar_beams: 360       # LDS-01/02: 360 beams, 0.12-3.5 m
lidar_range_min: 0.12  # [m]
lidar_range_max: 3.5   # [m]
lidar_angle_min: 0.0
description: ROBOTIS TurtleBot3 Burger with its LDS lidar
