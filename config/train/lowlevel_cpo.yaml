# CPO training of the low-level policy, the shipped recipe (zenav/train/lowlevel.py:
# TrainConfig; `zenav train lowlevel --algo cpo` reads this file): the recipe
# config/train/lowlevel_cpo_indoor_hurry10.yaml, which trained models/lowlevel_cpo.safetensors, writing
# to the shipped model's path. Its chain of bases ends at lowlevel_cpo_v1.yaml (the first
# shipped recipe); docs/learning.md tells why each step.
base: config/train/lowlevel_cpo_indoor_hurry10.yaml   # this file names what it changes
run_dir: runs/lowlevel_cpo
model: models/lowlevel_cpo.safetensors
