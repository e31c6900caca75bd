# CPO with the cost horizon of lowlevel_cpo_costhorizon.yaml, pedestrians weighing 3x walls and a limit of 0.01: tried (docs/learning.md).
# `zenav train lowlevel --algo cpo --config config/train/lowlevel_cpo_costhorizon_pedcost.yaml`
base: config/train/lowlevel_cpo_costhorizon.yaml   # this file names what it changes
env: config/train/lowlevel_env_pedcost.yaml
run_dir: runs/lowlevel_cpo_costhorizon_pedcost
model: runs/lowlevel_cpo_costhorizon_pedcost/model.safetensors
cpo:
  cost_limit: 0.01           # looser than the shipped 0.005
