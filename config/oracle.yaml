# Oracle (zenav/planning/oracle.py: OracleConfig). Training and evaluation only.
# The paper shapes its high-level reward with A* on a 0.5 m grid. Inflated by the robot radius,
# a 0.5 m grid closes 0.9 m doors (their free band is 0.4 m, narrower than a cell), so the
# default here is 0.1 m; set 0.5 to reproduce the paper's grid where doors are wide.
resolution: 0.1        # [m]
robot_radius: 0.2      # [m] inflation (the sim robot's footprint)
ompl_time_s: 0.3       # [s] OMPL optimal-planner budget per query (0: grid path only)
ompl_planner: RRTstar  # RRTstar | PRMstar | BITstar | InformedRRTstar
los_step: 0.25         # line-of-sight sampling step, in cells
snap_cells: 3          # a point in an inflated cell reads the nearest free cell this close
