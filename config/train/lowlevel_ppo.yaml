# PPO training (the baseline) of the low-level policy (zenav/train/lowlevel.py: TrainConfig).
# `zenav train lowlevel --algo ppo` reads this file.
base: config/train/lowlevel_cpo_v1.yaml   # this file names what it changes
algo: ppo
rollout_steps: 128          # ticks per env per iteration: 4096 steps a batch
run_dir: runs/lowlevel_ppo
model: models/lowlevel_ppo.safetensors
