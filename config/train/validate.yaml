# zenav train validate (zenav/train/highlevel.py: ValidateConfig): sub-goal models side by
# side with the A* oracle, the mapless local planner and random sectors on the same fresh
# held-out episodes of the training env (config/train/highlevel_env.yaml, evaluation maps).
models:                     # the shipped model first, then those before it
  - models/highlevel_ddqn_nstep_long.safetensors
  - models/highlevel_ddqn_nstep.safetensors
  - models/highlevel_ddqn_trail.safetensors
  - models/highlevel_ddqn.safetensors
episodes: 400
seed: 50000                 # first episode seed, apart from the trainer's (eval_seed 777 on)
# shares of the successes whose way (the straight moves between decision points) is longer
# than these multiples of the A* distance from the start. 2.9: the deployed time limit is
# 4 x the shortest path at full speed (config/eval.yaml) and the shipped CPO policy drives
# at about 0.73 of full speed, so a longer way times out deployed.
detour_ratios: [2.0, 2.9]
