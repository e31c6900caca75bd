# High-level training env where the trained low-level policy drives each sub-goal
# (zenav/train/highlevel_env.py).
# As config/train/highlevel_env_trail.yaml but for `mover: policy`: a sub-goal the low level
# cannot reach without contact is a bad one (its -20), so the high level learns the low level.
# The mover is the careful CPO policy (short cost horizon), which the shipped sub-goal model
# leads into time-outs on home2 (docs/learning.md).
base: config/train/highlevel_env_trail.yaml   # this file names what it changes
mover: policy                 # straight (idealized, fast) | policy (the trained low level drives)
lowlevel_model: models/lowlevel_cpo_costhorizon.safetensors  # the careful CPO policy (docs/learning.md)
