# Low-level training env, tried and not shipped (docs/learning.md): as config/train/lowlevel_env.yaml,
# with half the fresh starts' pedestrians blind to the robot. Ranges are [min, max].
base: config/train/lowlevel_env.yaml   # this file names what it changes
unyielding_p: 0.5             # share of fresh starts whose pedestrians do not see the robot
