# Low-level fine-tuning env (second CPO stage, config/train/lowlevel_cpo_peds.yaml): as
# config/train/lowlevel_env.yaml, with more pedestrians from the start and a wider berth for them
# in the cost (walls keep the 0.1 m zone: doors leave no more).
base: config/train/lowlevel_env.yaml   # this file names what it changes
pedestrians: [4, 20]          # never an empty world: the skill being refined is yielding
ped_near_distance: 0.3        # [m] a pedestrian this close to the robot's surface costs near_cost
