# The robot's half on a real TurtleBot3 running ROS 2 (docs/turtlebot3.md): the driver takes the
# sim's place, the safety filter stays on the robot. The laptop half is launch/laptop.yaml,
# unchanged. The robot's router links to the ROS 2 side's Zenoh on the robot (zenoh-bridge-
# ros2dds or rmw_zenoh) and listens for the laptop on TLS port 7448 (7447 is the ROS side's).
name: turtlebot3
namespace: tb3
endpoint: tls/localhost:0
router: config/zenoh/turtlebot3.json5
listen: [tls/0.0.0.0:7448]
zenoh: config/zenoh/robot_node.json5
external: [goal, cmd/raw]
nodes:
  - id: driver
    service: turtlebot3
    config: config/services/turtlebot3.yaml
    machine: robot
  - id: safety
    service: safety
    config: config/services/safety.yaml
    machine: robot
    args: [--set, mode=realtime, --set, robot=turtlebot3_burger]  # its limits, footprint, lidar
