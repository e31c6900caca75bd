# Low-level fine-tuning env (second CPO stage, config/train/lowlevel_cpo_pedcost.yaml): as
# config/train/lowlevel_env.yaml, with pedestrians weighing three times what walls do in the cost.
base: config/train/lowlevel_env.yaml   # this file names what it changes
ped_cost_scale: 3.0           # contact or near miss with a pedestrian: three times the cost
