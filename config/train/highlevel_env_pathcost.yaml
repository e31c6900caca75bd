# High-level training env with a cost per metre driven (zenav/train/highlevel_env.py): the
# shipped env (config/train/highlevel_env_trail.yaml) plus `path_cost` (an addition to the
# paper's reward: with mu = 1 the return then counts the metres between decisions, so detours
# cost what they cost the deployed robot's time; docs/learning.md).
base: config/train/highlevel_env_trail.yaml   # this file names what it changes
path_cost: 1.0                # reward per metre between decision points, subtracted (0: the paper's)
