# highlevel service (services/highlevel.py); defaults are the dataclass's.
highlevel: config/highlevel.yaml
perception: config/perception.yaml
policy: ""            # "" = the core config's policy (ddqn)
goal_topic: goal
