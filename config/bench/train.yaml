# zenav bench train (zenav/bench.py: TrainBenchConfig)
lowlevel_iterations: 3  # timed iterations per low-level trainer (8192 / 4096 steps each)
highlevel_steps: 100    # timed decisions of the high-level trainer, one update each
highlevel_demos: 10     # demonstrations collected before (untimed)
highlevel_config: config/train/highlevel_trail.yaml   # the high-level recipe timed: the shipped first stage (`zenav train highlevel`'s default)
