# CPO low-level policy, a second stage (docs/learning.md): fine-tuning the shipped model with a
# cost per contact instead of per tick in contact.
base: config/train/lowlevel_cpo_peds.yaml   # this file names what it changes
env: config/train/lowlevel_env_onset.yaml
run_dir: runs/lowlevel_cpo_onset
model: runs/lowlevel_cpo_onset/model.safetensors
