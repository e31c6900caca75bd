# Larger procedural maps for the high level (config/train/highlevel_large.yaml): as
# config/worlds/procedural.yaml, up to 30 m floors, so routes with long detours occur.
size: [10.0, 30.0]            # [m] floor width and height: up to office-sized floors
room: [3.5, 6.0]              # [m] target room size
door: [0.9, 1.4]              # [m] door width
extra_door_p: 0.3             # chance of a door on a wall outside the spanning tree
open_wall_p: 0.15             # chance such a wall is dropped (open areas)
corridor_p: 0.3               # chance of a corridor along one side
corridor_width: 1.4           # [m]
boxes: [1.0, 4.0]             # per 100 m^2
cylinders: [0.5, 2.5]         # per 100 m^2
box_size: [0.4, 1.6]          # [m]
cylinder_radius: [0.15, 0.4]  # [m]
traps: [0, 3]                 # U-shaped traps per map
trap_size: [1.8, 3.0]         # [m] side of a U-trap
clearance: 0.8                # [m] kept free around doors and between clutter
wall_thickness: 0.1           # [m]
min_task_distance: 4.0        # [m] start-goal distance of the sampling task
