# Ablation run "astar" (docs/results.md, "High-level ablations"): the paper's comparison of
# reward guidance (A*, Euclidean, sparse) and of the map input (LOMap vs raw lidar), on plain
# DDQN + HER without demonstrations, all else as config/train/highlevel_paper.yaml.
env: config/train/ablation/env_astar.yaml
seed: 0
total_steps: 3000
hidden: 256
channels: [16, 32, 32]
lr: 0.0003
gamma: 0.95
batch: 64
buffer: 100000
target_every: 500
updates_per_step: 1
learning_starts: 300
eps_start: 1.0
eps_end: 0.05
eps_decay: 2000
her_p: 0.5
her_goals: 4
demo_episodes: 0
demo_fraction: 0.0
pretrain_updates: 0
margin: 0.8
margin_weight: 1.0
grad_clip: 10.0
eval_every: 1000
eval_episodes: 30
eval_seed: 777
checkpoint_every: 1000
threads: 1
run_dir: runs/ablation_astar
model: runs/ablation_astar/model.safetensors
