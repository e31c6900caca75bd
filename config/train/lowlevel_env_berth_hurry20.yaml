# The pedestrian berth's env (lowlevel_env_berth.yaml) with twice its time penalty (-0.2 a tick,
# as lowlevel_env_indoor_hurry20.yaml): the berth made the robot slower indoors as well, where
# the hierarchy drives. A candidate (docs/learning.md).
base: config/train/lowlevel_env_berth.yaml   # this file names what it changes
step_reward: -0.2             # r_step per control tick
