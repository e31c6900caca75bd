# CPO cross-fitted as lowlevel_cpo_crossfit.yaml with a limit near the policy's cost: tried, not shipped (docs/learning.md).
# `zenav train lowlevel --algo cpo --config config/train/lowlevel_cpo_crossfit_limit05.yaml`
base: config/train/lowlevel_cpo_crossfit.yaml   # this file names what it changes
run_dir: runs/lowlevel_cpo_crossfit_limit05
model: runs/lowlevel_cpo_crossfit_limit05/model.safetensors
cpo:
  cost_limit: 0.05           # near the cost the shipped policy runs at (0.10-0.16)
