# High-level DDQN, a third stage (zenav/train/highlevel.py: DQNConfig): the shipped 3-step model
# trained on where its decisions fall when deployed: each next decision is due once the robot
# is within the congestion's update distance of the sub-goal (0.5-2 m), as the planner's
# update rule has it, not at the sub-goal (config/train/highlevel_env_congestion.yaml).
# `zenav train highlevel --config config/train/highlevel_congestion.yaml`
env: config/train/highlevel_env_congestion.yaml
init: models/highlevel_ddqn_nstep_long.pt   # starts from these weights (their metadata is kept)
n_step: 3                   # TD targets over 3 decisions (1: the one-step target)
seed: 2
total_steps: 8000           # agent decisions
hidden: 256
channels: [16, 32, 32]
goal_sigma: 0.5
trail_sigma: 0.5
lr: 0.0001
gamma: 0.95
batch: 64
buffer: 100000
target_every: 500
updates_per_step: 1
learning_starts: 500
eps_start: 0.1
eps_end: 0.02
eps_decay: 6000
her_p: 0.5
her_goals: 4
demo_episodes: 1000         # demonstrations stay in the batches (margin loss) ...
demo_fraction: 0.25
pretrain_updates: 0         # ... but the network is trained already
margin: 0.8
margin_weight: 1.0
grad_clip: 10.0
eval_every: 2000
eval_episodes: 200
eval_seed: 777
checkpoint_every: 1000
threads: 1
tensorboard: true           # also TensorBoard event files in run_dir/tb (tensorboard --logdir runs)
run_dir: runs/highlevel_congestion
model: runs/highlevel_congestion/model.pt
