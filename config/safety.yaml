# Safety filter (zenav/safety/core.py: SafetyConfig). One YAML block per zone.
radius: 0.2                 # [m] the robot's footprint (config/robots/sim.yaml)
static_margin: 0.05         # [m] extra clearance to static returns
moving_margin: 0.15         # [m] extra clearance to tracked moving objects
pedestrian_radius: 0.25     # [m] assumed radius of a tracked object
horizon_s: 2.0              # [s] rollout of the commanded (v, w)
dt_s: 0.1                   # [s] rollout step
scales: 8                   # approach zone's speed scale to 2^-8 (two batched grids, 16 x 16)
cluster_gap: 0.3            # [m] consecutive returns closer than this form one cluster
max_object_width: 1.0       # [m] wider clusters are walls, never tracked
min_cluster_points: 2
gate: 2.0                   # [m/s] association gate grows with the prediction time ...
gate_min: 0.5               # [m] ... from this
alpha: 0.5                  # tracker position gain
beta: 0.3                   # tracker velocity gain
moving_speed: 0.2           # [m/s] slower tracks are treated as static returns
track_timeout_s: 0.5        # [s] drop a track not seen for this long
max_age_s: 0.35             # [s] a scan or odometry older than this (vs the command) stops the robot
trap_epsilon: 0.005         # [m] a rollout never closer than now minus this always passes
zones:                      # the most restrictive wins (stop > slowdown > approach)
  - {kind: stop, time_s: 0.4}                  # contact within 0.4 s at the full command: stop
  - {kind: slowdown, time_s: 1.0, factor: 0.5} # within 1 s: at most half speed
  - {kind: approach, time_s: 1.5}              # else the fastest scale keeping contact >= 1.5 s away
