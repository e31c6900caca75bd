# The shipped CPO recipe (lowlevel_cpo_indoor_hurry10.yaml) from scratch with a 0.3 m berth for
# pedestrians in the cost (config/train/lowlevel_env_berth.yaml); docs/learning.md.
base: config/train/lowlevel_cpo_indoor_hurry10.yaml   # this file names what it changes
env: config/train/lowlevel_env_berth.yaml
run_dir: runs/lowlevel_cpo_berth
model: runs/lowlevel_cpo_berth/model.safetensors
