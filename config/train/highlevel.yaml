# High-level DDQN training (zenav/train/highlevel.py: DQNConfig), the recipe of
# models/highlevel_ddqn.safetensors, the sub-goal model before the shipped one
# (`zenav train highlevel --config config/train/highlevel.yaml`): the paper's
# (config/train/highlevel_paper.yaml) with the goal drawn into the map as one more plane
# (goal_sigma, an addition; docs/learning.md). One torch thread, as it was trained beside a
# low-level run. The shipped recipe adds a trail: config/train/highlevel_trail.yaml.
env: config/train/highlevel_env.yaml
seed: 0
total_steps: 20000          # agent decisions after pretraining (one high-level step each)
hidden: 256                 # width of the layer after the encoder
channels: [16, 32, 32]      # conv widths (5x5/2, 3x3/2, 3x3/2)
goal_sigma: 0.5             # [m] the goal as a Gaussian plane beside the LOMaps (0: the paper's input)
lr: 0.0003
gamma: 0.95                 # per decision (episodes take ~5 decisions)
batch: 64
buffer: 100000              # transitions per buffer (agent, demonstrations)
target_every: 500           # updates between target-network copies
updates_per_step: 1
learning_starts: 500        # agent decisions before updates start
eps_start: 0.3              # masked epsilon-greedy (Q is pretrained: little random play needed)
eps_end: 0.02
eps_decay: 10000            # decisions
her_p: 0.5                  # share of relabelled transitions (hindsight, future strategy)
her_goals: 4                # future positions kept per episode as relabelled goals
demo_episodes: 3000         # A* oracle episodes (a documented addition: DQfD, Hester et al. 2018)
demo_fraction: 0.25         # share of each batch drawn from demonstrations
pretrain_updates: 8000      # updates on demonstrations before acting
margin: 0.8                 # DQfD large-margin loss: expert sector ahead by this much
margin_weight: 1.0
grad_clip: 10.0
eval_every: 2000            # decisions
eval_episodes: 100          # held-out maps
eval_seed: 777
checkpoint_every: 2000
threads: 1
tensorboard: true          # also TensorBoard event files in run_dir/tb (tensorboard --logdir runs)
run_dir: runs/highlevel_ddqn
model: models/highlevel_ddqn.safetensors
