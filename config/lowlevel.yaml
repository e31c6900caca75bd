# Low-level controller (zenav/policy/lowlevel.py: LowLevelConfig).
policy: cpo             # cpo (the paper's, default) | ppo (its baseline) | dwa (classical)
robot: sim              # limits from config/robots/sim.yaml
models:                 # the learned policies' weights (zenav train lowlevel writes them)
  cpo: models/lowlevel_cpo.safetensors
  ppo: models/lowlevel_ppo.safetensors
hidden: [256, 256]      # what they were trained with; checked against each model's metadata
history: 4              # frames: now + previous 3 (paper)
v_min: 0.0              # [m/s] learned policies drive forward only
dwa:                    # zenav/policy/dwa.py: DWAConfig
  v_samples: 9
  w_samples: 21
  horizon_s: 2.0        # [s] prediction horizon
  predict_dt: 0.1       # [s]
  window_dt: 0.3        # [s] the window: speeds reachable in this time
  heading_weight: 0.3   # x heading error at the end / pi
  goal_weight: 1.0      # x change of goal distance / the horizon's reach
  clearance_weight: 0.5 # x max(0, 1 - clearance / clearance_cap)
  speed_weight: 0.2     # x v / v_max (a reward)
  safety_margin: 0.07   # [m] extra clearance every trajectory keeps (tuned on home1/office1:
                        # 0.05 collided, the lidar reads nothing nearer than 0.3 m; 0.1 froze in doors)
  clearance_cap: 0.6    # [m]
  point_stride: 2       # every 2nd beam
  stuck_turn_speed: 1.0 # [rad/s] when nothing is admissible
  stall_speed: 0.05     # [m/s] below this short of the goal, keep moving if that is safe
  detour:               # out of a local minimum (zenav/policy/dwa.py: Detour)
    enabled: true
    window_s: 6.0       # [s] the goal no nearer by progress_m for this long ...
    progress_m: 0.3     # [m] ... (a sub-goal that moves this far in the world starts afresh)
    angle: 1.5708       # [rad] ... steer for the goal turned this far toward the freer side ...
    clear_m: 1.5        # [m] ... until a lane toward the goal is free this far (or to the goal) ...
    margin_m: 0.07      # [m] ... the lane: the robot's width plus this each side (safety_margin)
    max_s: 8.0          # [s] ... or this long at most
recovery:               # learned policies pinned against an obstacle (zenav/policy/recovery.py)
  enabled: true
  stall_ticks: 5        # ticks of commanded motion with the wheels stalled in contact ...
  min_command: 0.1      # [m/s] ... commanding at least this ...
  stall_speed: 0.02     # [m/s] ... while odometry reads below this ...
  contact_range: 0.6    # [m] ... with a return this close: touching (robot radius 0.2 + 0.15), or
                        # held still short of it by the safety filter (its stop zone: 0.4 s at
                        # up to 0.8 m/s, plus its margin); both are stuck the same way
  clear_range: 0.65     # [m] then turn in place until nothing is this close ...
  clear_half_angle: 1.65  # [rad] ... within this of the heading (a little over 90 deg)
  turn_speed: 1.0       # [rad/s]
  max_ticks: 40         # give control back after this many ticks in any case
crowd:                  # a second model of the learned policy among moving objects (docs/learning.md)
  models:
    cpo: models/lowlevel_cpo_berth.safetensors   # the CPO recipe with a 0.3 m berth for people in its cost
  detector: freespace   # what tells a mover: freespace (default) | track
  distance: 3.0         # [m] a mover this near (d_s) selects the crowd model ...
  hold_s: 2.0           # [s] ... until none has been for this long
  lag: 3                # [ticks] freespace: returns of this scan are compared with the scan this
  free_margin: 0.15     # [m] many ticks before; one this much nearer than that scan's ray
  min_run: 4            # toward it reached, on this many consecutive beams, is a mover
  tracking: config/safety.yaml          # track: the safety filter's tracker settings
  moving_speed: 0.2     # [m/s] track: a track this fast ...
  min_travel: 0.8       # [m] ... and this far from where it was first seen is a mover
  patience_s: 10.0      # [s] the crowd model in charge this long without bringing the robot ...
  patience_progress: 0.5  # [m] ... this much nearer its sub-goal (frozen in a crowd): ...
  bold_s: 3.0           # [s] ... the shipped model drives for this long, then the crowd model
  new_subgoal: 0.25     # [m] a sub-goal that moved this far (odometry frame) starts the count anew
watchdog:               # learned policies busy without progress (zenav/policy/watchdog.py; Nav2's progress checker)
  enabled: false        # off in the deployed graph: while its DWA drives, the control path's p99 goes
                        # from 6 to 14 ms (docs/benchmarks.md); the report's rows with the filter run
                        # it (config/report.yaml), `zenav eval --watchdog on` for one run
  window_s: 8.0         # [s] the robot no nearer its sub-goal by progress_m for this long ...
  progress_m: 0.5       # [m]
  hold_s: 10.0          # [s] ... DWA (dwa:, with its detour) drives toward it this long, then the policy again
  new_subgoal: 0.25     # [m] a sub-goal that moved this far (odometry frame) starts the count anew
