# The shipped CPO recipe (lowlevel_cpo_indoor_hurry10.yaml) trained from scratch on the env with
# grazing sub-goal lines (lowlevel_env_tight.yaml). `zenav train lowlevel --algo cpo --config
# config/train/lowlevel_cpo_tight.yaml`; docs/learning.md, "Where office2's contacts come
# from" (stop 57: slow, as the careful recipes; the weights were not kept).
base: config/train/lowlevel_cpo_indoor_hurry10.yaml   # this file names what it changes
env: config/train/lowlevel_env_tight.yaml
run_dir: runs/lowlevel_cpo_tight
model: runs/lowlevel_cpo_tight/model.safetensors
