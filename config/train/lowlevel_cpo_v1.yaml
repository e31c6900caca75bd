# CPO training of the low-level policy (zenav/train/lowlevel.py: TrainConfig): the recipe of
# models/lowlevel_cpo_v1.safetensors, the first shipped CPO model, and the base every other low-level
# recipe names. `zenav train lowlevel --algo cpo --config config/train/lowlevel_cpo_v1.yaml`.
algo: cpo
env: config/train/lowlevel_env.yaml
seed: 0
total_steps: 2400000        # env steps (control ticks x envs)
rollout_steps: 256          # ticks per env per iteration: 8192 steps a batch
gamma: 0.99
lam: 0.95
cost_gamma: 0.99
cost_lam: 0.95
hidden: [256, 256]          # three fully connected layers (paper)
log_std: -0.5
critic_lr: 0.001
critic_epochs: 5
critic_minibatch: 1024
curriculum_frac: 0.5        # pedestrian cap ramps over the first half
curriculum_start: 2
eval_every: 10              # iterations
eval_episodes: 96           # sub-goals on held-out maps, full pedestrian range
eval_seed: 12345
checkpoint_every: 5
threads: 1                  # torch threads (the two trainings shipped ran side by side on two cores)
tensorboard: true          # also TensorBoard event files in run_dir/tb (tensorboard --logdir runs)
run_dir: runs/lowlevel_cpo_v1
model: models/lowlevel_cpo_v1.safetensors
select_episodes: 0          # 0: export the best periodic evaluation (as v1); N: the best of
select_top: 8               # the select_top best kept actors on N fresh held-out sub-goals
select_seed: 54321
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
