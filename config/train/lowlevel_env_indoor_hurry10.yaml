# Low-level training env with more indoor maps and a larger time penalty (step_reward -0.1 instead
# of -0.05): the careful recipe drove at three quarters of full speed even in open space. The
# shipped CPO model's env.
base: config/train/lowlevel_env_indoor.yaml   # this file names what it changes
step_reward: -0.1             # r_step per control tick
