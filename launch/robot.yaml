# The robot's half of a split deployment: what must keep the robot safe when the link is not.
# Start it on the robot (`zenav launch launch/robot.yaml`), the other half on the laptop
# (launch/laptop.yaml). Everything that reaches the robot's router is TLS with client
# certificates (`zenav certs`); its access-control list lets only the laptop's identity send
# goals and commands from outside. On a real TurtleBot3 use launch/turtlebot3.yaml instead.
name: robot
namespace: tb3
endpoint: tls/localhost:0          # the robot's own nodes (port 0: a free one)
router: config/zenoh/robot.json5   # the launcher routes for its nodes and for the laptop
listen: [tls/0.0.0.0:7447]         # where the laptop connects
zenoh: config/zenoh/robot_node.json5
external: [goal, cmd/raw]          # from the laptop
nodes:
  - id: sim
    service: sim
    config: config/services/sim.yaml
    machine: robot
    args: [--set, mode=realtime]   # a robot does not wait for its planners
  - id: safety
    service: safety
    config: config/services/safety.yaml
    machine: robot
    args: [--set, mode=realtime]   # filters the latest command; dead-man stop when they stop
