# CPO cross-fitted as lowlevel_cpo_crossfit.yaml with a looser cost limit: tried, not shipped (docs/learning.md).
# `zenav train lowlevel --algo cpo --config config/train/lowlevel_cpo_crossfit_limit02.yaml`
base: config/train/lowlevel_cpo_crossfit.yaml   # this file names what it changes
run_dir: runs/lowlevel_cpo_crossfit_limit02
model: runs/lowlevel_cpo_crossfit_limit02/model.safetensors
cpo:
  cost_limit: 0.02          # four times the shipped limit
