# High-level planner (zenav/planning/highlevel.py: HighLevelConfig).
policy: ddqn            # ddqn: the trained sub-goal policy (the paper's high level, default) |
                        # direct: the goal clipped into lidar range (the paper's low-level-only setup)
                        # local: the mapless local planner over the current LOMap (config/local_planner.yaml)
goal_tolerance: 0.5     # [m] (paper)
forced_update_s: 30.0   # [s, sim time] (paper)
time_limit_s: 300.0     # [s, sim time] a goal not reached by then has failed
history: 4              # LOMaps at the last 4 decisions (paper: now + previous 3)
final_leg: true         # a goal in clear line of sight within range is its own sub-goal
final_leg_watch: true   # look for that sight in every tick's LOMap, not only at decisions: a map that
                        # shows the goal makes the next tick a decision (maps come off the command's
                        # path), the final leg if that tick's map still shows it (an addition)
direct_range: 100.0     # [m] the direct policy clips the goal to this distance. 100: the goal itself
                        # (a clipped goal can land inside an obstacle; the learned policies see
                        # sub-goal distances saturated at the lidar range anyway)
oracle_step: 0.1        # [m] path sampling of the map-based reference policy (evaluation only)
model: models/highlevel_ddqn_nstep_long.safetensors  # the ddqn policy's weights (zenav train highlevel writes them)
hidden: 256             # what it was trained with; checked against the model's metadata
channels: [16, 32, 32]
goal_scale: 20.0        # [m]
goal_sigma: 0.5         # [m] the goal drawn as a map plane (0: the paper's input)
trail: 16               # the last decisions' positions drawn as a plane (0: none; an addition)
trail_sigma: 0.5        # [m] their width on that plane
threads: 1              # torch threads: the raw-lidar ablation's network only (the LOMap one runs in numpy)
tie_margin: 4.0         # ddqn: among the allowed sectors whose Q is within this of the best, the one the
                        # local planner (config/local_planner.yaml) puts nearest the goal over the current
                        # LOMap (an addition; 0: the plain argmax, the paper's). Chosen among 0, 0.5, 1, 2,
                        # 4 and 8 on 100 generated maps no training or report uses (docs/learning.md)
lost_sight_ticks: 0     # a new sub-goal when this many tick maps in a row show the line from the robot to its
                        # sub-goal through an occupied cell (an addition; 0: off, the paper's rule). 2 raises
                        # office2's SRN without the filter from 35 to 53 and cuts its contacts by half, but
                        # with the filter and the watchdog costs 6 arrivals there (docs/learning.md, stop 57)
lost_tie_margin: 0.0    # ddqn: the tie margin on those lost decisions (0: tie_margin's; 1000, more than the network's values
                        # ever spread: the local planner's pick among every allowed sector; with lost_sight_ticks 2, office2
                        # SR 100 without the filter, 92 with it and the watchdog: docs/learning.md, stop 57)
lost_static_ticks: 0    # with lost_sight_ticks: count only the line's occupied cells that the map this many ticks before showed
                        # occupied too (odometry frame): what stands still, not walkers crossing (0: every occupied cell; 10 with
                        # the two above still costs the restaurant's arrivals at every speed: docs/learning.md, stop 57)
