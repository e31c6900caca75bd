# The mover-flag recipe (lowlevel_cpo_movers.yaml) with the berth for flagged movers only
# (config/train/lowlevel_env_flagberth.yaml): one model for the crowd switch's two; docs/learning.md.
base: config/train/lowlevel_cpo_movers.yaml   # this file names what it changes
env: config/train/lowlevel_env_flagberth.yaml
run_dir: runs/lowlevel_cpo_flagberth
model: runs/lowlevel_cpo_flagberth/model.safetensors
