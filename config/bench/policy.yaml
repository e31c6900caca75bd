# zenav bench policy (zenav/bench.py: PolicyBenchConfig)
scenario: home2         # the observations come from the start of a home2 episode
seed: 0
steps: 300              # timed decisions per level
warmup: 20
paced_steps: 100        # calls once per lidar period (as the services run them: cold caches)
rate_hz: 10.0
