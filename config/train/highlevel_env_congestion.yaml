# High-level training env whose decisions fall where the deployed planner makes them
# (zenav/train/highlevel_env.py, update_rule): as config/train/highlevel_env_trail.yaml (the
# shipped model's), but the next decision is due once the robot is within the congestion's
# update distance of the sub-goal, not at the sub-goal.
maps: 512                     # training maps: procedural seeds map_seed .. map_seed + 511
map_seed: 0
eval_map_seed: 2000000        # held-out maps (evaluation, the generalization table)
procedural: config/worlds/procedural.yaml
perception: config/perception.yaml
sim: config/sim/default.yaml
reward: astar                 # astar (paper) | euclid | sparse (the paper's ablation)
reward_grid: 0.2              # [m] A* grid. The paper's 0.5 m closes 0.9 m doors once inflated
                              # by the robot radius (docs/design.md, "oracle grid").
arrival_reward: 100.0         # (paper)
step_reward: -1.0             # per sub-goal (paper)
progress_weight: 1.0          # mu (paper)
bad_reward: -20.0             # sub-goal near or blocked by an obstacle (paper)
bad_clearance: 0.05           # [m] "near": point clearance below robot radius + this
goal_tolerance: 0.5           # [m] (paper)
max_subgoals: 30              # decisions per episode before it is cut off
min_task_distance: 4.0        # [m] start-goal distance
history: 4                    # LOMaps of this and the previous three decisions (paper)
goal_scale: 20.0              # [m] goal distance / this, clipped to 1, in the observation
mover: straight               # straight (idealized, fast) | policy (the trained low level drives)
policy_steps: 120             # ticks the low-level mover gets per sub-goal
policy_reach: 0.5             # [m] the low-level mover is done this close to the sub-goal
update_rule: congestion       # reach (at the sub-goal) | congestion (the deployed rule: within d_u)
update_check: 0.1             # [m] the straight mover tests the rule this often along its way
lowlevel: cpo                 # the low-level mover's policy
lowlevel_model: ""            # its weights ("": those config/lowlevel.yaml names)
input: lomap                  # lomap (paper) | lidar (ablation: the raw scan)
trail: 16                     # positions at the last 16 decisions in the observation (an addition; 0: none)
