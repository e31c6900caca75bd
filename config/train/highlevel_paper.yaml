# High-level DDQN with the paper's input (the LOMaps and the goal polar, no goal plane): the
# recipe of the first shipped model and the base of the ablations (docs/learning.md).
# `zenav train highlevel --config config/train/highlevel_paper.yaml`.
base: config/train/highlevel.yaml   # this file names what it changes
threads: 2
run_dir: runs/highlevel_paper
model: runs/highlevel_paper/model.safetensors   # the first shipped model came from this recipe
goal_sigma: 0.0
