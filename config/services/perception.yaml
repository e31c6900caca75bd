# perception service (services/perception.py); defaults are the dataclass's.
perception: config/perception.yaml
scan_topic: scan
keep_last: false      # true: in real time, skip scans when behind
