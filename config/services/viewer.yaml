# viewer service (services/viewer.py): connect Foxglove to ws://host:port
host: 127.0.0.1     # 0.0.0.0 to watch from another machine
port: 8765
rate_hz: 10.0
perception: config/perception.yaml
robot_radius: 0.2   # [m] drawn footprint
sdk_log_level: CRITICAL  # the Foxglove SDK's own log lines: none (they can hang a stopping server)
