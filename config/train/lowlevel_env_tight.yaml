# Low-level training env of the shipped CPO model (lowlevel_env_indoor_hurry10.yaml) where half
# the sub-goals in sight lie along a line that grazes an obstacle: the robot's surface passes
# within 0.2 m of one somewhere on the way, as a sub-goal through a 1 m door or past a corner
# does when a mask's straight-line test lets it through. Under the hierarchy the shipped model
# touches door jambs in such turns (docs/learning.md, "Where office2's contacts come from",
# stop 57; neither model trained on it was kept).
base: config/train/lowlevel_env_indoor_hurry10.yaml   # this file names what it changes
tight_p: 0.5                  # sub-goals in sight whose line grazes an obstacle ...
tight_band: 0.2               # [m] ... the robot's surface within this of it along the way
