# Evaluation (zenav/eval/runner.py: EvalConfig).
backend: fast            # fast | pybullet
time_limit_factor: 4.0   # an episode may take 4 x (shortest path / max speed) of sim time ...
min_time_s: 60.0         # ... but at least 60 s
stuck_speed: 0.05        # [m/s] slower than this away from the goal counts as time stuck
