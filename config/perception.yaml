# Perception core (zenav/perception/core.py: PerceptionConfig). Paper values marked (paper).
beams: 1080                 # policy lidar geometry (paper): 1080 beams over 360 deg
angle_min: -3.141592653589793
range_min: 0.3              # [m] (paper)
range_max: 6.0              # [m] (paper)
max_invalid_fraction: 0.2   # a scan with more unknown beams is flagged degraded
lomap_size: 48              # cells per side: 48 x 0.25 m = 12 m, the lidar's reach both ways
lomap_resolution: 0.25      # [m]
lomap_step: 0.5             # ray-march step, in cells
sector_distance_bins: 15    # (paper) 15 distance bins over the lidar range
sector_angle_bins: 15       # (paper) 15 angle bins over 360 deg
robot_radius: 0.2           # [m] the sim robot's footprint (config/robots/sim.yaml)
sector_margin: 0.1          # [m] extra clearance of an allowed sub-goal point
path_margin: 0.0            # [m] extra clearance of the straight path to it
pool: 30                    # (paper) min of every 30 beams -> 36 values
safe_distance: 3.0          # [m] d_s (paper)
congestion_alpha: 0.25      # (paper)
congestion_beta: 0.25       # (paper)
update_min: 0.5             # [m] (paper)
update_max: 2.0             # [m] (paper)
