# The simulator alone, in lockstep: drive it from outside (tests, `zenav eval --graph`).
name: sim-only
namespace: tb3
endpoint: tcp/127.0.0.1:0        # 0: the launcher picks a free port; nodes connect to it
zenoh: config/zenoh/local.json5
external: [cmd/safe]             # commands come from outside this graph
nodes:
  - id: sim
    service: sim
    config: config/services/sim.yaml
    machine: robot
    restart: {policy: on-failure, max_restarts: 3, backoff_s: 0.5, backoff_max_s: 4.0}
