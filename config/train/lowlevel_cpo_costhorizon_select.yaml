# The careful recipe (lowlevel_cpo_costhorizon_long.yaml, same seed) with its export chosen on
# 1536 fresh held-out sub-goals among the 8 best kept actors, not on the periodic evaluation alone.
# `zenav train lowlevel --algo cpo --config config/train/lowlevel_cpo_costhorizon_select.yaml`
base: config/train/lowlevel_cpo_costhorizon_long.yaml   # this file names what it changes
run_dir: runs/lowlevel_cpo_costhorizon_select
model: runs/lowlevel_cpo_costhorizon_select/model.safetensors
select_episodes: 1536       # the export: best on this many fresh held-out sub-goals ...
select_top: 8               # ... among the 8 best kept actors by their periodic evaluation
