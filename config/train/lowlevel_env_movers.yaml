# The berth env (lowlevel_env_berth.yaml) with the mover flags in the observation: each frame
# also says, per pooled sector, whether a moving object is in it, by the crowd switch's
# free-space test on the scans (zenav/policy/features.py: MoverTest; nothing from the sim's
# truth). With it one network can keep the berth from people and pass furniture at pace.
base: config/train/lowlevel_env_berth.yaml   # this file names what it changes
movers: true
mover_test:
  lag: 3            # [ticks] the scan compared with
  margin: 0.15      # [m] a return this much nearer than that scan's ray moved in
  run: 4            # [beams] on this many consecutive beams or more
  distance: 3.0     # [m] returns within d_s only
