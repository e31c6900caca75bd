# The shipped CPO model fine-tuned on the env with grazing sub-goal lines
# (lowlevel_env_tight.yaml): half the steps of a from-scratch run, starting from the shipped
# actor with fresh critics. docs/learning.md, "Where office2's contacts come from" (stop 57:
# no better in office2's doors; the weights were not kept).
base: config/train/lowlevel_cpo_tight.yaml   # this file names what it changes
total_steps: 1200000        # fine-tuning steps on top of the shipped model
curriculum_start: 20        # the full pedestrian range from the start (the shipped model met it)
critic_warmup: 10           # fresh critics fitted before the actor moves
init: models/lowlevel_cpo.safetensors
run_dir: runs/lowlevel_cpo_tight_finetune
model: runs/lowlevel_cpo_tight_finetune/model.safetensors
