# TurtleBot3 Burger (ROBOTIS e-Manual, "Specifications"; turtlebot3_teleop's BURGER_MAX_*).
name: turtlebot3_burger
max_v: 0.22           # [m/s] maximum translational velocity
max_w: 2.84           # [rad/s] maximum rotational velocity
radius: 0.105         # [m] footprint: 138 x 178 mm body, wheels included
lidar_beams: 360      # LDS-01/LDS-02: 1 degree steps over the full circle
lidar_range: [0.12, 3.5]   # [m]
