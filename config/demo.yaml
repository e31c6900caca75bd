# zenav demo (zenav/demo.py: DemoConfig)
graph: launch/sim.yaml
scenario: home1          # the embedded default scenario
task: 0
seed: 0
backend: pybullet        # the demo shows the PyBullet sim; eval defaults to the fast backend
speedup: 1.0             # real-time factor
max_wall_s: 240.0        # [s] give up after this
goal_repeat_s: 1.0       # [s] re-send the goal until the planner acknowledges it
progress_every_s: 1.0    # [s]
gif_frames: 120          # --gif: at most this many frames ...
gif_fps: 10              # ... played at this rate
