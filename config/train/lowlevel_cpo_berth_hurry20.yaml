# The pedestrian berth's recipe (lowlevel_cpo_berth.yaml) with twice its time penalty
# (config/train/lowlevel_env_berth_hurry20.yaml); docs/learning.md.
base: config/train/lowlevel_cpo_berth.yaml   # this file names what it changes
env: config/train/lowlevel_env_berth_hurry20.yaml
run_dir: runs/lowlevel_cpo_berth_hurry20
model: runs/lowlevel_cpo_berth_hurry20/model.safetensors
