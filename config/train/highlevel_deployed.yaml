# High-level DDQN, a third stage (zenav/train/highlevel.py: DQNConfig): the shipped 3-step model
# trained where its decisions are made as deployed: the shipped CPO policy drives each sub-goal
# and the next decision falls within the congestion's update distance of it
# (config/train/highlevel_env_deployed.yaml). Tried, not shipped (docs/learning.md):
# `zenav train highlevel --config config/train/highlevel_deployed.yaml`
base: config/train/highlevel_policy_shipped.yaml   # this file names what it changes
env: config/train/highlevel_env_deployed.yaml
seed: 3
total_steps: 10000          # agent decisions
run_dir: runs/highlevel_deployed
model: runs/highlevel_deployed/model.safetensors
