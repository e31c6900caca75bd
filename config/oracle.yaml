# Oracle (zenav/planning/oracle.py: OracleConfig). Training and evaluation only.
# The paper shapes its high-level reward with A* on a 0.5 m grid. Inflated by the robot radius,
# a 0.5 m grid closes 0.9 m doors (their free band is 0.4 m, narrower than a cell), so the
# default here is 0.1 m; set 0.5 to reproduce the paper's grid where doors are wide.
resolution: 0.1        # [m]
robot_radius: 0.2      # [m] inflation (the sim robot's footprint)
ompl_time_s: 0.0       # [s] OMPL optimal-planner (RRT*) refinement budget per query. 0: the taut
                       # grid path only, the default: a time budget makes the planner's result
                       # depend on CPU load, and SPL / SNT must be the same on every run and
                       # machine (serial, parallel, Ray, through the graph). 0.3 refines.
ompl_planner: RRTstar  # RRTstar | PRMstar | BITstar | InformedRRTstar
los_step: 0.25         # line-of-sight sampling step, in cells
snap_cells: 3          # a point in an inflated cell reads the nearest free cell this close
