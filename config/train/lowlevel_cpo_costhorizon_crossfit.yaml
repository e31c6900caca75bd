# CPO cross-fitted (as lowlevel_cpo_crossfit_limit05.yaml) with the cost horizon of lowlevel_cpo_costhorizon.yaml: tried, not shipped (docs/learning.md).
# `zenav train lowlevel --algo cpo --config config/train/lowlevel_cpo_costhorizon_crossfit.yaml`
base: config/train/lowlevel_cpo_costhorizon.yaml   # this file names what it changes
run_dir: runs/lowlevel_cpo_costhorizon_crossfit
model: runs/lowlevel_cpo_costhorizon_crossfit/model.safetensors
cpo:
  cost_limit: 0.05           # near the cost the shipped policy runs at (0.10-0.16)
  cross_fit: true           # the step's predicted changes from two halves of the batch, each against the other
