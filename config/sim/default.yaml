# Simulation parameters shared by both backends (zenav/sim/world.py: SimConfig).
dt: 0.1                 # [s] control period (10 Hz, the lidar rate)
robot: sim              # config/robots/sim.yaml
lidar_noise_std: 0.0    # [m] Gaussian range noise, off by default
lidar_dropout: 0.0      # probability a beam reads NaN, off by default
spawn_margin: 0.1       # [m] extra clearance of sampled starts and goals
max_pedestrians: 32     # capacity of the batched backend
pedestrians:            # social force model, Helbing & Molnar (1995)
  tau: 0.5              # [s] relaxation time
  V0: 2.1               # [m^2/s^2] pedestrian repulsion strength
  sigma: 0.3            # [m] pedestrian repulsion range
  delta_t: 2.0          # [s] step of the other's motion in the elliptical potential
  U0: 10.0              # [m^2/s^2] wall repulsion strength
  R: 0.2                # [m] wall repulsion range
  phi: 1.7453292519943295   # [rad] half field of view (100 deg)
  c_fov: 0.5            # weight of forces from behind
  v_max_factor: 1.3     # speed cap / desired speed
  goal_tol: 0.5         # [m] waypoint reached
  robot_scale: 1.0      # robot repulsion relative to a pedestrian's
  substeps: 2           # integration substeps per sim step
  spawn_clearance: 0.1  # [m]
  robot_keepout: 1.0    # [m] no spawn this close to the robot's start or goal
  random_waypoints: 16  # waypoints of a random-goal loop
  sight_draws: 3        # candidates drawn per waypoint of a scenario's loops in sight (in_sight)
  ped_cutoff: 3.0       # [m] pedestrian interactions ignored beyond (force < 1e-3 m/s^2)
  wall_cutoff: 2.0      # [m] wall interactions ignored beyond (force < 0.01 m/s^2)
  robot_wall_scale: 0.05 # pedestrians also keep off the robot like off an obstacle (0: off)
  cross_half_length: [3.0, 6.0]   # [m] half length of a route across the robot's path
