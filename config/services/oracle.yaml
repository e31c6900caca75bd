# oracle service (services/oracle.py); defaults are the dataclass's.
oracle: config/oracle.yaml
max_scenarios: 8
