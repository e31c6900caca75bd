# TurtleBot3 driver (services/turtlebot3.py: TurtleBot3Config): a ROS 2 robot's scan, odom and
# cmd_vel over Zenoh, as zenoh-bridge-ros2dds or rmw_zenoh name them; CDR via rosbags.
mode: bridge                  # bridge (zenoh-bridge-ros2dds) | rmw_zenoh
distro: humble                # ROS 2 distribution of the robot's messages (type hashes)
domain_id: 0                  # ROS_DOMAIN_ID (rmw_zenoh keys start with it)
ros_namespace: ""             # the robot's ROS namespace, e.g. tb3_0
scan_topic: scan
odom_topic: odom
cmd_vel_topic: cmd_vel
cmd_topic: cmd/safe           # zenav input: the safety filter's output
robot: turtlebot3_burger       # config/robots/: the command limits
cmd_timeout_s: 0.5            # [s, wall] no command this long -> the driver sends a stop itself
poll_s: 0.05                  # [s] timer period
