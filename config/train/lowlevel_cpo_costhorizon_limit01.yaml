# CPO with the cost horizon of lowlevel_cpo_costhorizon.yaml and a looser cost limit: tried, not shipped (docs/learning.md).
# `zenav train lowlevel --algo cpo --config config/train/lowlevel_cpo_costhorizon_limit01.yaml`
base: config/train/lowlevel_cpo_costhorizon.yaml   # this file names what it changes
run_dir: runs/lowlevel_cpo_costhorizon_limit01
model: runs/lowlevel_cpo_costhorizon_limit01/model.safetensors
cpo:
  cost_limit: 0.01           # looser than the shipped 0.005
