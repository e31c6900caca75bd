# safety service (services/safety.py)
safety: config/safety.yaml
perception: config/perception.yaml
robot: ""              # config/robots/<robot>: guard this robot (limits, footprint, lidar minimum
                       # range) instead of config/safety.yaml's; launch/turtlebot3.yaml sets it
mode: lockstep          # lockstep | realtime (the demo sets realtime)
cmd_in: cmd/raw
cmd_out: cmd/safe
cmd_timeout_s: 0.5      # [s, wall] real time: no command this long -> stop (dead-man)
poll_s: 0.05            # [s]
