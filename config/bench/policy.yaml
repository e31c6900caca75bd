# zenav bench policy (zenav/bench.py: PolicyBenchConfig)
scenario: home2         # the observations come from the start of a home2 episode
seed: 0
steps: 300              # timed decisions per level
warmup: 20
