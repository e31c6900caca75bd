# High-level DDQN, a third stage (zenav/train/highlevel.py: DQNConfig): the shipped 3-step model
# trained on where its decisions fall when deployed: each next decision is due once the robot
# is within the congestion's update distance of the sub-goal (0.5-2 m), as the planner's
# update rule has it, not at the sub-goal (config/train/highlevel_env_congestion.yaml).
# `zenav train highlevel --config config/train/highlevel_congestion.yaml`
base: config/train/highlevel_policy_shipped.yaml   # this file names what it changes
env: config/train/highlevel_env_congestion.yaml
run_dir: runs/highlevel_congestion
model: runs/highlevel_congestion/model.safetensors
