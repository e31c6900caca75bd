# The crowd model's recipe (lowlevel_cpo_berth.yaml: the shipped recipe with a 0.3 m berth for
# pedestrians in the cost) with the mover flags as an input (lowlevel_env_movers.yaml), so that
# one model can do both the crowd model's and the shipped model's work; docs/learning.md.
base: config/train/lowlevel_cpo_berth.yaml   # this file names what it changes
env: config/train/lowlevel_env_movers.yaml
run_dir: runs/lowlevel_cpo_movers
model: runs/lowlevel_cpo_movers/model.safetensors
