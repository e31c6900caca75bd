# A second stage of the shipped CPO model with the careful recipe's cost horizon (about 1.5 s):
# once the constraint acts, does it make the shipped (fast) policy safer among pedestrians?
# `zenav train lowlevel --algo cpo --config config/train/lowlevel_cpo_costhorizon_stage2.yaml`
algo: cpo
env: config/train/lowlevel_env.yaml
seed: 0
total_steps: 1200000        # fine-tuning steps on top of the shipped first stage
rollout_steps: 256          # ticks per env per iteration: 8192 steps a batch
gamma: 0.99
lam: 0.95
cost_gamma: 0.95           # the cost's horizon: about the second or two in which a contact is caused
cost_lam: 0.9
hidden: [256, 256]          # three fully connected layers (paper)
log_std: -0.5
critic_lr: 0.001
critic_epochs: 5
critic_minibatch: 1024
curriculum_frac: 0.5        # pedestrian cap ramps over the first half
curriculum_start: 20        # the full pedestrian range from the start
eval_every: 10              # iterations
eval_episodes: 192          # sub-goals on held-out maps, full pedestrian range
eval_seed: 12345
checkpoint_every: 5
threads: 1                  # torch threads (the two trainings shipped ran side by side on two cores)
tensorboard: true          # also TensorBoard event files in run_dir/tb (tensorboard --logdir runs)
run_dir: runs/lowlevel_cpo_costhorizon_stage2
model: runs/lowlevel_cpo_costhorizon_stage2/model.pt
init: models/lowlevel_cpo.pt          # the shipped first stage
critic_warmup: 10           # fresh critics fitted before the actor moves
ppo:                        # (unused by cpo)
  lr: 0.0003
  clip: 0.2
  epochs: 10
  minibatch: 1024
  ent_coef: 0.0
  max_grad_norm: 0.5
  target_kl: 0.02
  cost_penalty: 0.0
cpo:
  delta: 0.02               # KL trust region
  cost_limit: 0.005         # cost per tick: e.g. one contact tick or five near ticks in 200
  damping: 0.1
  cg_iters: 10
  fisher_fraction: 0.25
  backtrack_coef: 0.8
  backtrack_iters: 10
  cross_fit: false          # the shipped same-batch estimates
select_episodes: 1536       # the export: best on this many fresh held-out sub-goals ...
select_top: 8               # ... among the 8 best kept actors by their periodic evaluation
select_seed: 54321
