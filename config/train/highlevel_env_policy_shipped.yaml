# High-level training env where the shipped low-level policy drives each sub-goal
# (zenav/train/highlevel_env.py). As config/train/highlevel_env_policy.yaml but with the shipped
# CPO policy as the mover: a sub-goal it cannot reach without contact is a bad one (its -20).
base: config/train/highlevel_env_policy.yaml   # this file names what it changes
lowlevel_model: ""            # the shipped CPO policy (config/lowlevel.yaml)
