# Low-level training env of the shipped recipe (lowlevel_env_indoor_hurry10.yaml) with a wider
# berth for pedestrians in the cost: a pedestrian within 0.3 m of the robot's surface costs a
# near miss, walls keep the 0.1 m zone (doors leave no more). The scenes the hierarchy drives
# have no people, so the berth should cost the robot pace only where people are.
base: config/train/lowlevel_env_indoor_hurry10.yaml   # this file names what it changes
ped_near_distance: 0.3        # [m] a pedestrian this close to the robot's surface costs near_cost
