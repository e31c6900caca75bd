# High-level training env whose decisions fall where the deployed planner makes them
# (zenav/train/highlevel_env.py, update_rule): as config/train/highlevel_env_trail.yaml (the
# shipped model's), but the next decision is due once the robot is within the congestion's
# update distance of the sub-goal, not at the sub-goal.
base: config/train/highlevel_env_trail.yaml   # this file names what it changes
update_rule: congestion       # reach (at the sub-goal) | congestion (the deployed rule: within d_u)
