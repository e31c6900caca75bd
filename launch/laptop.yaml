# The laptop's half of a split deployment: perception and both planners, wherever there is
# compute. It connects to the robot (launch/robot.yaml) over TLS as "laptop"; give the robot's
# endpoint with --connect or $ZENAV_CONNECT (e.g. tls/192.168.1.20:7447). Any node moves between
# halves by moving it between the two files: every topic goes through both routers.
name: laptop
namespace: tb3
endpoint: tcp/127.0.0.1:7448       # the laptop's own nodes (and `zenav goal`) connect here
router: config/zenoh/laptop.json5
connect: [tls/localhost:7447]      # the robot (default: both halves on this machine)
zenoh: config/zenoh/laptop_node.json5
external: [scan, odom, goal]       # sensors from the robot, goals from the user
nodes:
  - id: perception
    service: perception
    config: config/services/perception.yaml
    machine: laptop
    args: [--set, mode=realtime]   # the control path has the cores first (realtime_defer_s)
  - id: highlevel
    service: highlevel
    config: config/services/highlevel.yaml
    machine: laptop
    args: [--set, mode=realtime]   # the control path has the cores first (realtime_defer_s)
  - id: lowlevel
    service: lowlevel
    config: config/services/lowlevel.yaml
    machine: laptop
    args: [--set, mode=realtime]   # the newest sub-goal, the crowd switch after the command
