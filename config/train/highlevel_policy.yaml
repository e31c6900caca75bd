# High-level DDQN, a third stage (zenav/train/highlevel.py: DQNConfig): the shipped 3-step model
# trained on where the careful CPO policy drives every sub-goal
# (config/train/highlevel_env_policy.yaml) instead of the idealized straight mover, so that it
# picks sub-goals that controller reaches in time and without contact. Demonstrations (the A*
# oracle) are driven the same way. Tried, not shipped (docs/learning.md):
# `zenav train highlevel --config config/train/highlevel_policy.yaml` (43 min here)
base: config/train/highlevel_trail_nstep.yaml   # this file names what it changes
env: config/train/highlevel_env_policy.yaml
init: models/highlevel_ddqn_nstep_long.safetensors   # starts from these weights (their metadata is kept)
seed: 2
total_steps: 12000          # agent decisions
demo_episodes: 1000         # demonstrations stay in the batches (margin loss) ...
checkpoint_every: 1000
run_dir: runs/highlevel_policy
model: runs/highlevel_policy/model.safetensors
