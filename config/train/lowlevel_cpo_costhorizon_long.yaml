# CPO with the cost horizon of lowlevel_cpo_costhorizon.yaml, trained as long as the shipped run: the safest low level among pedestrians, not shipped yet (docs/learning.md).
# `zenav train lowlevel --algo cpo --config config/train/lowlevel_cpo_costhorizon_long.yaml`
base: config/train/lowlevel_cpo_costhorizon.yaml   # this file names what it changes
total_steps: 2400000        # env steps (control ticks x envs), as the shipped run
run_dir: runs/lowlevel_cpo_costhorizon_long
model: runs/lowlevel_cpo_costhorizon_long/model.safetensors
