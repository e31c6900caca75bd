# The navigation graph in simulation, with the Foxglove viewer (ws://127.0.0.1:8765):
# sim -> perception -> highlevel -> lowlevel -> safety -> sim.
name: sim-viewer
namespace: tb3
endpoint: tcp/127.0.0.1:0        # 0: the launcher picks a free port; nodes connect to it
zenoh: config/zenoh/local.json5
external: [goal]                 # goals come from the user (zenav demo, eval)
nodes:
  - id: sim
    service: sim
    config: config/services/sim.yaml
    machine: robot
  - id: safety
    service: safety
    config: config/services/safety.yaml
    machine: robot
  - id: perception
    service: perception
    config: config/services/perception.yaml
    machine: laptop
  - id: highlevel
    service: highlevel
    config: config/services/highlevel.yaml
    machine: laptop
  - id: lowlevel
    service: lowlevel
    config: config/services/lowlevel.yaml
    machine: laptop
  - id: oracle
    service: oracle
    config: config/services/oracle.yaml
    machine: laptop
    restart: {policy: on-failure, max_restarts: 2}
  - id: viewer
    service: viewer
    config: config/services/viewer.yaml
    machine: laptop
