# The mapless local planner's sub-goals (zenav/planning/local.py: LocalPlannerConfig;
# `policy: local` in config/highlevel.yaml, `zenav eval --policy local-cpo`): the allowed sector
# nearest the goal by a Dijkstra distance over the current LOMap. Chosen on the training env's
# maps (docs/learning.md), never on a test scene.
inflate: 1            # [cells] occupied cells grow to their neighbours within 1 cell (no diagonals; 0.25 m cells, the robot radius 0.2 m)
unknown_cost: 1.0     # a metre through an unknown cell costs this many free ones (1: optimistic)
trail: 16             # the robot's positions at its last 16 decisions for this goal ...
trail_cost: 2.0       # ... make a metre near them cost this much more ...
trail_radius: 0.75    # [m] ... within this distance
