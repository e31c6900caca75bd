# High-level DDQN, second stage (zenav/train/highlevel.py: DQNConfig): the shipped trail model
# (config/train/highlevel_trail.yaml) trained on with 3-step TD targets, a lower learning rate
# and little exploration, its export chosen on 200 held-out episodes instead of 100.
base: config/train/highlevel_trail.yaml   # this file names what it changes
init: models/highlevel_ddqn_trail.safetensors   # starts from these weights (their metadata is kept)
n_step: 3                   # TD targets over 3 decisions (1: the one-step target)
seed: 1
total_steps: 16000          # agent decisions
lr: 0.0001
eps_start: 0.1
eps_decay: 6000
pretrain_updates: 0         # the network is trained already (the demonstrations stay in the batches)
eval_episodes: 200
run_dir: runs/highlevel_nstep
model: models/highlevel_ddqn_nstep.safetensors
