# lowlevel service (services/lowlevel.py); defaults are the dataclass's.
lowlevel: config/lowlevel.yaml
perception: config/perception.yaml
policy: ""            # "" = the core config's policy (cpo)
cmd_topic: cmd/raw    # the safety filter's input
mode: lockstep        # lockstep (evaluation, tests: a tick waits for its own sub-goal) |
                      # realtime (demo, robot: the newest sub-goal; the command never waits
                      # for the high level)
subgoal_max_age_s: 0.5  # [s, sensor clock] real time: stop when the newest sub-goal answered
                        # a tick this far from the one acted on (the high level re-sends it
                        # every tick: 5 ticks at the lidar's 10 Hz)
