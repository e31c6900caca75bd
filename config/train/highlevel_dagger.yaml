# High-level DDQN, a third stage (zenav/train/highlevel.py: DQNConfig): the shipped 3-step model
# trained on with every state it visits labelled by the A* oracle's sector and the margin loss
# applied there too (expert_labels: DAgger-style, Ross et al. 2011; an addition): the
# demonstrations only show the expert's own states, and the shipped model fails in states the
# expert never visits (on home2 it drives past the bedroom's door and round the room again).
# Decisions fall where the deployed planner makes them (config/train/highlevel_env_congestion.yaml).
# Tried, not shipped (docs/learning.md):
# `zenav train highlevel --config config/train/highlevel_dagger.yaml`
base: config/train/highlevel_congestion.yaml   # this file names what it changes
expert_labels: true         # the oracle labels the agent's own states (margin loss on them)
seed: 4
total_steps: 10000          # agent decisions
run_dir: runs/highlevel_dagger
model: runs/highlevel_dagger/model.safetensors
