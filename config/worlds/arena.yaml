# Open training arenas for the low-level policy (zenav/worlds/procedural.py: ProceduralConfig):
# one room (room size above the floor size), clutter, no traps, like the open test site but
# smaller and denser. Seeds shared with nothing else (config/train/lowlevel_env.yaml).
size: [8.0, 18.0]             # [m] floor width and height
room: [100.0, 100.0]          # [m] larger than the floor: a single room, no interior walls
door: [0.9, 1.4]              # [m] (unused: no interior walls)
extra_door_p: 0.0
open_wall_p: 0.0
corridor_p: 0.0
corridor_width: 1.4           # [m] (unused)
boxes: [0.5, 4.0]             # per 100 m^2
cylinders: [0.5, 4.0]         # per 100 m^2
box_size: [0.3, 1.6]          # [m]
cylinder_radius: [0.1, 0.4]   # [m]
traps: [0, 0]
trap_size: [1.8, 3.0]         # [m] (unused)
clearance: 0.7                # [m] kept free between clutter
wall_thickness: 0.1           # [m]
min_task_distance: 1.0        # [m] (the env samples its own sub-goals)
