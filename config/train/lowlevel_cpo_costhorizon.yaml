# CPO with a cost horizon of about a second and a half (cost_gamma 0.95, cost_lam 0.9): tried, not shipped (docs/learning.md).
# `zenav train lowlevel --algo cpo --config config/train/lowlevel_cpo_costhorizon.yaml`
base: config/train/lowlevel_cpo_v1.yaml   # this file names what it changes
total_steps: 1600000        # env steps (control ticks x envs)
cost_gamma: 0.95           # the cost's horizon: about the second or two in which a contact is caused
cost_lam: 0.9
eval_episodes: 192          # sub-goals on held-out maps, full pedestrian range
run_dir: runs/lowlevel_cpo_costhorizon
model: runs/lowlevel_cpo_costhorizon/model.safetensors
select_top: 10
