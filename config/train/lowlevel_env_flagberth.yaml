# The mover-flag env (lowlevel_env_movers.yaml: the berth env with one mover flag per pooled
# sector in each frame) with the berth charged only where the observation flags a mover: a
# pedestrian within 0.3 m of the robot's surface costs a near miss when a sector it covers has
# its flag set; one standing or walking away, like every wall, only within the 0.1 m zone. The
# policy can then tell from its input where the wider berth costs, and keep the shipped
# model's pace elsewhere.
base: config/train/lowlevel_env_movers.yaml   # this file names what it changes
berth_movers_only: true
