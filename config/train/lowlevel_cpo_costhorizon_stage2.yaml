# A second stage of the shipped CPO model with the careful recipe's cost horizon (about 1.5 s):
# once the constraint acts, does it make the shipped (fast) policy safer among pedestrians?
# `zenav train lowlevel --algo cpo --config config/train/lowlevel_cpo_costhorizon_stage2.yaml`
base: config/train/lowlevel_cpo_costhorizon_select.yaml   # this file names what it changes
total_steps: 1200000        # fine-tuning steps on top of the shipped first stage
curriculum_start: 20        # the full pedestrian range from the start
run_dir: runs/lowlevel_cpo_costhorizon_stage2
model: runs/lowlevel_cpo_costhorizon_stage2/model.safetensors
init: models/lowlevel_cpo_v1.safetensors       # the first shipped model (v1)
critic_warmup: 10           # fresh critics fitted before the actor moves
