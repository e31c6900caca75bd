# The selected careful recipe (lowlevel_cpo_costhorizon_select.yaml) on more indoor maps
# (config/train/lowlevel_env_indoor.yaml: 60 % instead of 30 %), where the hierarchy drives.
# `zenav train lowlevel --algo cpo --config config/train/lowlevel_cpo_costhorizon_indoor.yaml`
base: config/train/lowlevel_cpo_costhorizon_select.yaml   # this file names what it changes
env: config/train/lowlevel_env_indoor.yaml
run_dir: runs/lowlevel_cpo_costhorizon_indoor
model: runs/lowlevel_cpo_costhorizon_indoor/model.safetensors
