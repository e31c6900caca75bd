# Low-level training env with more indoor maps (60 % instead of 30 %); as lowlevel_env.yaml otherwise.
base: config/train/lowlevel_env.yaml   # this file names what it changes
indoor_p: 0.6                 # share of procedural indoor maps; the rest are open arenas
