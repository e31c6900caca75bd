# Simulator service (services/sim.py: SimServiceConfig).
backend: pybullet          # pybullet | fast
scenario: home1            # shipped name or a scenario file
sim: config/sim/default.yaml
mode: lockstep             # lockstep (evaluation, tests) | realtime (demo)
speedup: 1.0               # real-time factor in realtime mode
lockstep_timeout_s: 2.0    # [s, wall] wait for command k, then step stopped (counted)
cmd_timeout_s: 0.5         # [s, wall] realtime: stop when the last command is older
cmd_topic: cmd/safe        # the safety filter's output
cmd_msg: safe_twist        # safe_twist | twist
autostart: true            # start an episode (seed, task) at start-up
seed: 0
task: 0
poll_s: 0.01               # [s] timer resolution of the service loop
