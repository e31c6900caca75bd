# High-level DDQN, a third stage (zenav/train/highlevel.py: DQNConfig): the shipped sub-goal
# model trained on with the mapless local planner (zenav/planning/local.py) as its demonstrator
# and as the label of every state it visits (DAgger-style margin), in place of the map's A*
# oracle, whose choices the network cannot infer from its input (docs/learning.md). The
# second stage's recipe otherwise.
base: config/train/highlevel_trail_nstep.yaml   # this file names what it changes
init: models/highlevel_ddqn_nstep_long.safetensors   # starts from the shipped weights
seed: 3
total_steps: 8000           # agent decisions
expert: local               # demonstrations and labels from the local planner
expert_labels: true
demo_episodes: 1000
run_dir: runs/highlevel_local
model: models/highlevel_ddqn_local.safetensors
