# Safety filter (zenav/safety/core.py: SafetyConfig). One YAML block per zone.
radius: 0.2                 # [m] the robot's footprint (config/robots/sim.yaml)
static_margin: 0.05         # [m] extra clearance to static returns
moving_margin: 0.15         # [m] extra clearance to tracked moving objects
pedestrian_radius: 0.25     # [m] assumed radius of a tracked object
centre_fit_iters: 3         # Gauss-Newton steps fitting that circle to a cluster's returns (0: a radius behind its nearest)
horizon_s: 2.0              # [s] rollout of the commanded (v, w)
dt_s: 0.1                   # [s] rollout step
scales: 8                   # approach zone's speed scale to 2^-8 (two batched grids, 16 x 16)
cluster_gap: 0.3            # [m] consecutive returns closer than this form one cluster
max_object_width: 1.0       # [m] wider clusters are walls, never tracked
min_cluster_points: 2
gate: 2.0                   # [m/s] association gate grows with the prediction time ...
gate_min: 0.5               # [m] ... from this
alpha: 0.7                  # tracker position gain (0.5 until stop 50, docs/results.md)
beta: 0.4                   # tracker velocity gain (0.3 until stop 50)
moving_speed: 0.2           # [m/s] slower tracks are treated as static returns
track_timeout_s: 0.5        # [s] drop a track not seen for this long
max_age_s: 0.35             # [s] a scan or odometry older than this (vs the command) stops the robot
trap_epsilon: 0.005         # [m] a rollout never closer than now minus this always passes
robot: sim                  # config/robots/<robot>.yaml: the limits the evade stage keeps to
evade:                      # pedestrians walk into a robot standing still as into one driving:
  enabled: true             # when even the filtered command runs into a tracked object ...
  resting_hit: true         # ... and stopping would be walked into too (false: whenever it does) ...
  time_s: 2.0               # [s] ... within this, send the command of a lattice ...
  v_steps: 5                # ... of speeds from the robot's v_min to v_max ...
  w_steps: 5                # ... and turn rates from -w_max to w_max ...
  enough_m: 0.3             # [m] ... that keeps farthest from contact (beyond this: clear alike;
                            #   0.5 until stop 48, docs/results.md) ...
  resolution_m: 0.01        # [m] ... to this; ties go to the command nearest the one asked for
  horizon_s: 1.5            # [s] the lattice is scored over this much of each rollout ...
  discount_mps: 0.2         # [m/s] ... a distance to a walker t s ahead counting this x t more
                            #   (pedestrians steer: a constant-velocity prediction holds less far out)
slide:                      # among walls and furniture: where the zones cut a forward command for a
  enabled: false            # static return ahead, send the command nearest it, of forward speeds ...
  scales: [1.0, 0.75, 0.5, 0.25]  # ... these shares of its own, with ...
  w_steps: 9                # ... this many turn rates from -w_max to w_max, that keeps clear ...
  time_s: 1.5               # [s] ... this long, rolled out from the current twist (off: the zones' verdict)
  blind_m: 0.05             # [m] not with a return read within this of the lidar's minimum range (nearer
                            #   surfaces read that range: how near they are is unknown)
free_space_test: true       # a fast track moves only if its returns moved into space seen free ...
movers:                     # ... (among furniture a corner's track seems to move as the robot drives)
  lag: 3                    # [ticks] against the scan this many ticks before
  margin: 0.15              # [m] a return this much nearer than that scan's ray toward it ...
  run: 4                    # ... on this many consecutive beams moved in
  distance: 6.0             # [m] returns within this are tested (the lidar's range)
mover_hold_s: 1.0           # [s] a track stays moving this long after its returns last moved in
zones:                      # the most restrictive wins (stop > slowdown > approach)
  - {kind: stop, time_s: 0.4}                  # contact within 0.4 s at the full command: stop
  - {kind: slowdown, time_s: 1.0, factor: 0.5} # within 1 s: at most half speed
  - {kind: approach, time_s: 1.5}              # else the fastest scale keeping contact >= 1.5 s away
