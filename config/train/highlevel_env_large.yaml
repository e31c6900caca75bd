# High-level training env on larger maps (config/train/highlevel_large.yaml).
base: config/train/highlevel_env.yaml   # this file names what it changes
procedural: config/worlds/procedural_large.yaml
max_subgoals: 50              # decisions per episode before it is cut off (larger maps)
