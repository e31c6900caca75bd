# highlevel service (services/highlevel.py); defaults are the dataclass's.
highlevel: config/highlevel.yaml
perception: config/perception.yaml
policy: ""            # "" = the core config's policy (ddqn)
goal_topic: goal
mode: lockstep        # lockstep (evaluation, tests: each tick's odometry at once) | realtime (demo, robot)
realtime_defer_s: 0.01  # [s] realtime: take a tick's odometry this long after it arrives, so the control
                      # path (lowlevel and filter, on the same odometry) has the cores first; a real-time
                      # lowlevel acts on the newest sub-goal, of an earlier tick (docs/benchmarks.md)
