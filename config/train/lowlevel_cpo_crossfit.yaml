# CPO with the split-batch (cross-fitted) step estimates, from scratch: tried, not shipped (docs/learning.md).
# `zenav train lowlevel --algo cpo --config config/train/lowlevel_cpo_crossfit.yaml`
base: config/train/lowlevel_cpo_v1.yaml   # this file names what it changes
total_steps: 1600000        # env steps (control ticks x envs)
eval_episodes: 192          # sub-goals on held-out maps, full pedestrian range
run_dir: runs/lowlevel_cpo_crossfit
model: runs/lowlevel_cpo_crossfit/model.safetensors
select_top: 10
cpo:
  cross_fit: true           # the step's predicted changes from two halves of the batch, each against the other
