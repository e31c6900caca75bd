# High-level DDQN on larger generated maps (a trial against the detours of config/scenarios/office_maze.yaml); as
# config/train/highlevel_paper.yaml otherwise. `zenav train highlevel --config` this.
base: config/train/highlevel.yaml   # this file names what it changes
env: config/train/highlevel_env_large.yaml
total_steps: 16000          # agent decisions after pretraining
run_dir: runs/highlevel_large
model: runs/highlevel_large/model.safetensors   # promoted to models/ only if it beats the shipped one
goal_sigma: 0.0
