# CPO low-level policy, a second stage tried and not shipped (docs/learning.md): fine-tuning
# the shipped model among more pedestrians with a wider berth in the cost.
base: config/train/lowlevel_cpo_v1.yaml   # this file names what it changes
env: config/train/lowlevel_env_peds.yaml
total_steps: 1200000        # fine-tuning steps on top of the first stage
curriculum_start: 20        # the full pedestrian range from the start
run_dir: runs/lowlevel_cpo_peds
model: runs/lowlevel_cpo_peds/model.safetensors   # an experiment, not shipped (docs/learning.md)
init: models/lowlevel_cpo_v1.safetensors       # the first shipped model (v1)
select_top: 10
