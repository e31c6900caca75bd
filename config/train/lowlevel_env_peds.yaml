# Low-level fine-tuning env (second CPO stage, config/train/lowlevel_cpo_peds.yaml): as
# config/train/lowlevel_env.yaml, with more pedestrians from the start and a wider berth for them
# in the cost (walls keep the 0.1 m zone: doors leave no more).
num_envs: 32
maps: 256
map_seed: 0
eval_map_seed: 1000000
indoor_p: 0.3
arena: config/worlds/arena.yaml
indoor: config/worlds/procedural.yaml
sim: config/sim/default.yaml
perception: config/perception.yaml
subgoal_distance: [1.0, 6.0]
visible_p: 0.7
arrive_radius: 0.4
max_steps: 250
chain_p: 0.7
pedestrians: [4, 20]          # never an empty world: the skill being refined is yielding
ped_speed: [0.3, 1.3]
ped_modes: [random, cross]
arrival_reward: 10.0
step_reward: -0.05
progress_reward: 1.0
spawn_margin: 0.15
near_start_p: 0.25
near_start_band: 0.3
near_distance: 0.1
near_cost: 0.2
ped_near_distance: 0.3        # [m] a pedestrian this close to the robot's surface costs near_cost
history: 4
v_min: 0.0
