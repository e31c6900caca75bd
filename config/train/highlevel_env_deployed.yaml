# High-level training env closest to deployment (zenav/train/highlevel_env.py): the shipped CPO
# policy drives every sub-goal (config/train/highlevel_env_policy_shipped.yaml) and the next
# decision is due where the deployed planner makes it, within the congestion's update distance
# of the sub-goal (update_rule, as config/train/highlevel_env_congestion.yaml).
base: config/train/highlevel_env_policy_shipped.yaml   # this file names what it changes
update_rule: congestion       # reach (at the sub-goal) | congestion (the deployed rule: within d_u)
