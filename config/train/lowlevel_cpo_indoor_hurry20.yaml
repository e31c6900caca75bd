# The careful indoor recipe (lowlevel_cpo_costhorizon_indoor.yaml) with a larger time penalty
# (config/train/lowlevel_env_indoor_hurry20.yaml): does it keep the safety and regain the pace?
# `zenav train lowlevel --algo cpo --config config/train/lowlevel_cpo_indoor_hurry20.yaml`
base: config/train/lowlevel_cpo_costhorizon_indoor.yaml   # this file names what it changes
env: config/train/lowlevel_env_indoor_hurry20.yaml
run_dir: runs/lowlevel_cpo_indoor_hurry20
model: runs/lowlevel_cpo_indoor_hurry20/model.safetensors
