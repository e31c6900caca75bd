# High-level DDQN, a third stage (zenav/train/highlevel.py: DQNConfig): the shipped 3-step model
# trained on where the shipped CPO policy drives every sub-goal
# (config/train/highlevel_env_policy_shipped.yaml), so that it learns to avoid the sub-goals that
# lead that controller into door jambs and corners (home2 SRN). Tried (docs/learning.md):
# `zenav train highlevel --config config/train/highlevel_policy_shipped.yaml`
base: config/train/highlevel_policy.yaml   # this file names what it changes
env: config/train/highlevel_env_policy_shipped.yaml
total_steps: 8000           # agent decisions
run_dir: runs/highlevel_policy_shipped
model: runs/highlevel_policy_shipped/model.safetensors
