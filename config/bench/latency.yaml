# zenav bench latency (zenav/bench.py: LatencyBenchConfig)
scenario: restaurant     # scans of a drive through it are replayed
graph: launch/sim.yaml   # its perception, highlevel, lowlevel and safety nodes are launched
ticks: 300               # timed ticks
warmup: 30               # untimed first ticks (numba compiles, Zenoh routes settle)
rate_hz: 10.0            # the lidar rate
goal_ahead: 8.0          # [m] the goal sits ahead of the start
seed: 0
composed: launch/sim_composed.yaml  # the same graph, perception and both planners in one process; timed after it
mode: realtime           # the four services as a robot runs them (lockstep: as evaluation)
compare_lockstep: true   # realtime: also time the lockstep graph end to end, in the same run
