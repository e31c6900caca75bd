# zenav bench sim (zenav/bench.py: SimBenchConfig)
scenario: restaurant   # 23 pedestrians
scans: 200             # timed scans per backend
warmup: 20             # untimed calls first (numba compile, caches)
single_steps: 500      # timed single-env steps (PyBullet runs a fifth of these)
batch_envs: 64         # envs of the batched fast backend
batch_steps: 100       # timed batched steps
seed: 0
