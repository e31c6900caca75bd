# safety service (services/safety.py)
safety: config/safety.yaml
perception: config/perception.yaml
mode: lockstep          # lockstep | realtime (the demo sets realtime)
cmd_in: cmd/raw
cmd_out: cmd/safe
cmd_timeout_s: 0.5      # [s, wall] real time: no command this long -> stop (dead-man)
poll_s: 0.05            # [s]
