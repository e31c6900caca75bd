# perception service (services/perception.py); defaults are the dataclass's.
perception: config/perception.yaml
scan_topic: scan
keep_last: false      # true: in real time, skip scans when behind
maps_worker: true     # LOMap and mask on a thread at idle CPU priority (a composed process: on its loop)
mode: lockstep        # lockstep (evaluation, tests: each scan at once) | realtime (demo, robot)
realtime_defer_s: 0.01   # [s] realtime: start on a scan this long after it arrives, so the control
                      # path (lowlevel and filter, on the same scan) has the cores first; perception
                      # feeds only the high level, which a real-time command does not wait for
                      # (docs/benchmarks.md, control-loop latency: 2 cores)
