# lowlevel service (services/lowlevel.py); defaults are the dataclass's.
lowlevel: config/lowlevel.yaml
perception: config/perception.yaml
policy: ""            # "" = the core config's policy (cpo)
cmd_topic: cmd/raw    # the safety filter's input
