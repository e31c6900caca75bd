# Low-level training env with more indoor maps (60 % instead of 30 %); as lowlevel_env.yaml otherwise.
num_envs: 32                  # worlds stepped together (numba, env-parallel)
maps: 256                     # training maps: seeds map_seed .. map_seed + maps - 1
map_seed: 0
eval_map_seed: 1000000        # held-out maps for the trainer's periodic evaluation
indoor_p: 0.6                 # share of procedural indoor maps; the rest are open arenas
arena: config/worlds/arena.yaml
indoor: config/worlds/procedural.yaml
sim: config/sim/default.yaml
perception: config/perception.yaml
subgoal_distance: [1.0, 6.0]  # [m] within lidar range
visible_p: 0.7                # sub-goals in straight-line sight (always on indoor maps); the
                              # rest may hide behind clutter: the policy must learn to go round
arrive_radius: 0.4            # [m] sub-goal reached (deployment switches at d_u >= 0.5 m)
max_steps: 250                # 25 s per sub-goal, ~3x the slowest direct drive
chain_p: 0.7                  # next sub-goal continues from the robot's state (as deployed)
pedestrians: [0, 20]          # curriculum: up to this many (more than the 15 of the test site)
ped_speed: [0.3, 1.3]         # [m/s] desired speeds (the restaurant test walks at 1.2)
ped_modes: [random, cross]
arrival_reward: 10.0          # r_arrival
step_reward: -0.05            # r_step per control tick
progress_reward: 1.0          # r_dist: per metre closer to the sub-goal
spawn_margin: 0.15            # [m] clearance of starts and sub-goals beyond the robot radius
near_start_p: 0.25            # fresh starts placed close to an obstacle (the hard cases) ...
near_start_band: 0.3          # [m] ... within this of the spawn clearance
near_distance: 0.1            # [m] closer than this to the robot's surface ...
near_cost: 0.2                # ... costs this per tick (contact costs 1): a denser cost signal
unyielding_p: 0.0             # share of fresh starts whose pedestrians do not see the robot
                              # (they never step aside: the policy does all the avoiding)
history: 4                    # frames per observation: now + previous 3 (paper)
v_min: 0.0                    # [m/s] the learned policy drives forward only (the paper's too)
