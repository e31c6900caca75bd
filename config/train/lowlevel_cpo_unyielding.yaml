# CPO from scratch among pedestrians who do not always yield: tried, not shipped (docs/learning.md).
# `zenav train lowlevel --algo cpo --config config/train/lowlevel_cpo_unyielding.yaml`
base: config/train/lowlevel_cpo_v1.yaml   # this file names what it changes
env: config/train/lowlevel_env_unyielding.yaml
total_steps: 1600000        # env steps (control ticks x envs)
eval_episodes: 192          # sub-goals on held-out maps, full pedestrian range
run_dir: runs/lowlevel_cpo_unyielding
model: runs/lowlevel_cpo_unyielding/model.safetensors
select_top: 10
