# High-level training env with a trail of past decisions (zenav/train/highlevel_env.py). As
# config/train/highlevel_env.yaml but for `trail` (an addition to the paper, docs/learning.md).
base: config/train/highlevel_env.yaml   # this file names what it changes
trail: 16                     # positions at the last 16 decisions in the observation (an addition; 0: none)
