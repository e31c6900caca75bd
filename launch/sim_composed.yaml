# The navigation graph of launch/sim.yaml with perception and both planners composed in one
# process (one Zenoh session, one thread: their messages to one another stay inside it, torch
# loads once). `zenav bench latency` times it beside launch/sim.yaml; docs/architecture.md.
# sim -> [perception -> highlevel -> lowlevel] -> safety -> sim.
name: sim_composed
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
    process: planners
  - id: highlevel
    service: highlevel
    config: config/services/highlevel.yaml
    machine: laptop
    process: planners
  - id: lowlevel
    service: lowlevel
    config: config/services/lowlevel.yaml
    machine: laptop
    process: planners
  - id: oracle
    service: oracle
    config: config/services/oracle.yaml
    machine: laptop
    restart: {policy: on-failure, max_restarts: 2}
