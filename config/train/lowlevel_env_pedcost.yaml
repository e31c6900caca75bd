# Low-level fine-tuning env (second CPO stage, config/train/lowlevel_cpo_pedcost.yaml): as
# config/train/lowlevel_env.yaml, with pedestrians weighing three times what walls do in the cost.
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
pedestrians: [0, 20]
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
contact_cost: 1.0
onset_cost: 0.0
ped_near_distance: 0.0
ped_cost_scale: 3.0           # contact or near miss with a pedestrian: three times the cost
history: 4
v_min: 0.0
