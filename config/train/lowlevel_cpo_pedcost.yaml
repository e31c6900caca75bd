# CPO low-level policy, a second stage (docs/learning.md): fine-tuning the shipped model with
# pedestrians weighted above walls in the cost, critics fitted before the actor moves.
base: config/train/lowlevel_cpo_peds.yaml   # this file names what it changes
env: config/train/lowlevel_env_pedcost.yaml
eval_episodes: 192          # sub-goals on held-out maps, full pedestrian range (less noise)
run_dir: runs/lowlevel_cpo_pedcost
model: runs/lowlevel_cpo_pedcost/model.safetensors
critic_warmup: 10           # iterations fitting the fresh critics before the actor moves
