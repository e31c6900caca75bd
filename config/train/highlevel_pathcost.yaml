# High-level DDQN, a third stage (zenav/train/highlevel.py: DQNConfig): the shipped sub-goal
# model trained on where every metre between decisions costs 1 (config/train/highlevel_env_pathcost.yaml),
# since its deployed failures are time limits after detours that its training return hardly
# charged for (docs/learning.md). The second stage's recipe otherwise.
base: config/train/highlevel_trail_nstep.yaml   # this file names what it changes
env: config/train/highlevel_env_pathcost.yaml
init: models/highlevel_ddqn_nstep_long.safetensors   # starts from the shipped weights
seed: 2
total_steps: 10000          # agent decisions
demo_episodes: 1000         # A* oracle episodes, in the batches with the margin loss
run_dir: runs/highlevel_pathcost
model: models/highlevel_ddqn_pathcost.safetensors
