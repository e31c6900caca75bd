# Procedural training maps (zenav/worlds/procedural.py: ProceduralConfig). Ranges are [min, max].
size: [10.0, 20.0]            # [m] floor width and height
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
traps: [0, 2]                 # U-shaped traps per map
trap_size: [1.8, 3.0]         # [m] side of a U-trap
clearance: 0.8                # [m] kept free around doors and between clutter
wall_thickness: 0.1           # [m]
min_task_distance: 4.0        # [m] start-goal distance of the sampling task
