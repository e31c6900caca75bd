# perception service (services/perception.py); defaults are the dataclass's.
perception: config/perception.yaml
scan_topic: scan
keep_last: false      # true: in real time, skip scans when behind
maps_worker: true     # LOMap and mask on a thread at idle CPU priority (a composed process: on its loop)
