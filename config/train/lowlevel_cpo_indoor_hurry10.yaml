# The shipped CPO recipe (models/lowlevel_cpo.safetensors, since 2026-12-18): the careful indoor recipe
# (lowlevel_cpo_costhorizon_indoor.yaml: a cost horizon of about 1.5 s, 60 % indoor maps, the
# export chosen on 1536 fresh held-out sub-goals) with twice the time penalty
# (config/train/lowlevel_env_indoor_hurry10.yaml), which gave back most of the pace the careful
# recipe had lost. `zenav train lowlevel --algo cpo` runs it through config/train/lowlevel_cpo.yaml.
base: config/train/lowlevel_cpo_costhorizon_indoor.yaml   # this file names what it changes
env: config/train/lowlevel_env_indoor_hurry10.yaml
run_dir: runs/lowlevel_cpo_indoor_hurry10
model: runs/lowlevel_cpo_indoor_hurry10/model.safetensors
