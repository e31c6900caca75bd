# High-level DDQN training, the shipped recipe (zenav/train/highlevel.py: DQNConfig;
# `zenav train highlevel`): config/train/highlevel.yaml with the robot's positions at its last 16
# decisions drawn as one more input plane (an addition: memory beyond the four LOMaps, for
# detours whose first part leads away from the goal; docs/learning.md).
base: config/train/highlevel.yaml   # this file names what it changes
env: config/train/highlevel_env_trail.yaml
trail_sigma: 0.5            # [m] the trail's points as Gaussians of this width on one more plane
run_dir: runs/highlevel_trail
model: models/highlevel_ddqn_trail.safetensors
