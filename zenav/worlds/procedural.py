"""Seeded procedural indoor maps for training: rooms, corridors, doors, clutter, U-shaped traps.

The floor is cut into a grid of rooms; a random spanning tree over neighbouring rooms gets
doors (so every room is reachable), extra doors add loops, some walls are dropped to make open
areas, an optional corridor runs along one side. Clutter (boxes, cylinders) and U-traps (three
walls open on one side) are placed with clearance so doors stay passable. The same seed always
gives the same map; training and evaluation use disjoint seed ranges (config/worlds).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from zenav.config import ROOT, load
from zenav.worlds.scenario import Scenario, scenario_from_dict


@dataclass(frozen=True)
class ProceduralConfig:
    """Generator parameters (ranges are [min, max]).

    size: floor width/height range [m]; room: target room size range [m];
    door: door width range [m]; extra_door_p: chance of a door on a non-tree wall;
    open_wall_p: chance a wall between rooms is dropped; corridor_p: chance of a corridor;
    corridor_width: [m]; boxes / cylinders: clutter count range per 100 m^2;
    box_size: [m]; cylinder_radius: [m]; traps: U-trap count range; trap_size: [m];
    clearance: free space kept around doors and between clutter [m];
    wall_thickness [m]; min_task_distance: start-goal distance of the sampling task [m].
    """

    size: tuple[float, float] = (10.0, 20.0)
    room: tuple[float, float] = (3.5, 6.0)
    door: tuple[float, float] = (0.9, 1.4)
    extra_door_p: float = 0.3
    open_wall_p: float = 0.15
    corridor_p: float = 0.3
    corridor_width: float = 1.4
    boxes: tuple[float, float] = (1.0, 4.0)
    cylinders: tuple[float, float] = (0.5, 2.5)
    box_size: tuple[float, float] = (0.4, 1.6)
    cylinder_radius: tuple[float, float] = (0.15, 0.4)
    traps: tuple[int, int] = (0, 2)
    trap_size: tuple[float, float] = (1.8, 3.0)
    clearance: float = 0.8
    wall_thickness: float = 0.1
    min_task_distance: float = 4.0


def load_procedural_config(path: str = "config/worlds/procedural.yaml") -> ProceduralConfig:
    return load(ProceduralConfig, ROOT / path)


def _doors_in(x0: float, x1: float, doors: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Wall pieces of the span [x0, x1] with the door intervals cut out."""
    pieces, cur = [], x0
    for a, b in sorted(doors):
        if a > cur:
            pieces.append((cur, a))
        cur = max(cur, b)
    if cur < x1:
        pieces.append((cur, x1))
    return [(a, b) for a, b in pieces if b - a > 1e-6]


def generate(seed: int, cfg: ProceduralConfig | None = None, robot_radius: float = 0.2) -> Scenario:
    """A random indoor scenario from ``seed`` (deterministic)."""
    cfg = cfg or ProceduralConfig()
    rng = np.random.default_rng(seed)
    W = float(rng.uniform(*cfg.size))
    H = float(rng.uniform(*cfg.size))
    walls: list[list[list[float]]] = [[[0, 0], [W, 0], [W, H], [0, H], [0, 0]]]
    y_lo = 0.0
    if rng.uniform() < cfg.corridor_p:
        y_lo = cfg.corridor_width  # a corridor along the bottom edge, opened to every room above
    nx = max(1, round(W / rng.uniform(*cfg.room)))
    ny = max(1, round((H - y_lo) / rng.uniform(*cfg.room)))
    xs = np.linspace(0, W, nx + 1)
    ys = np.linspace(y_lo, H, ny + 1)
    # spanning tree over rooms (randomised DFS) -> doors
    tree: set[tuple[tuple[int, int], tuple[int, int]]] = set()
    seen = {(0, 0)}
    stack = [(0, 0)]
    while stack:
        i, j = stack[-1]
        nbrs = [
            (i + di, j + dj)
            for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1))
            if 0 <= i + di < nx and 0 <= j + dj < ny and (i + di, j + dj) not in seen
        ]
        if not nbrs:
            stack.pop()
            continue
        n = nbrs[int(rng.integers(len(nbrs)))]
        tree.add(tuple(sorted([(i, j), n])))  # type: ignore[arg-type]
        seen.add(n)
        stack.append(n)
    door_spots: list[tuple[float, float]] = []

    def wall_with_doors(
        fixed: float, a0: float, a1: float, vertical: bool, connect: bool, open_wall: bool
    ) -> None:
        if open_wall:
            return
        doors = []
        if connect:
            w = float(rng.uniform(*cfg.door))
            margin = cfg.wall_thickness + 0.2
            if a1 - a0 - 2 * margin > w:
                s = float(rng.uniform(a0 + margin, a1 - margin - w))
                doors.append((s, s + w))
                mid = s + w / 2
                door_spots.append((fixed, mid) if vertical else (mid, fixed))
        for a, b in _doors_in(a0, a1, doors):
            walls.append([[fixed, a], [fixed, b]] if vertical else [[a, fixed], [b, fixed]])

    for i in range(nx):
        for j in range(ny):
            if i + 1 < nx:  # wall between (i, j) and (i+1, j)
                edge = ((i, j), (i + 1, j))
                conn = edge in tree or rng.uniform() < cfg.extra_door_p
                wall_with_doors(
                    float(xs[i + 1]),
                    float(ys[j]),
                    float(ys[j + 1]),
                    True,
                    conn,
                    edge not in tree and rng.uniform() < cfg.open_wall_p,
                )
            if j + 1 < ny:
                edge = ((i, j), (i, j + 1))
                conn = edge in tree or rng.uniform() < cfg.extra_door_p
                wall_with_doors(
                    float(ys[j + 1]),
                    float(xs[i]),
                    float(xs[i + 1]),
                    False,
                    conn,
                    edge not in tree and rng.uniform() < cfg.open_wall_p,
                )
    if y_lo > 0:
        for i in range(nx):  # corridor wall with one door into each bottom room
            wall_with_doors(y_lo, float(xs[i]), float(xs[i + 1]), False, True, False)
    # clutter and traps, kept clear of doors and of each other
    area = W * H
    placed: list[tuple[float, float, float]] = [(x, y, cfg.clearance) for x, y in door_spots]
    boxes, cylinders = [], []

    def free(x: float, y: float, r: float) -> bool:
        if x - r < 0.3 or y - r < 0.3 or x + r > W - 0.3 or y + r > H - 0.3:
            return False
        if any(math.hypot(x - px, y - py) < r + pr + cfg.clearance for px, py, pr in placed):
            return False
        # keep off interior walls
        for line in walls[1:]:
            for (ax, ay), (bx, by) in itertools.pairwise(line):
                t = np.clip(
                    ((x - ax) * (bx - ax) + (y - ay) * (by - ay))
                    / max((bx - ax) ** 2 + (by - ay) ** 2, 1e-9),
                    0,
                    1,
                )
                if (
                    math.hypot(x - (ax + t * (bx - ax)), y - (ay + t * (by - ay)))
                    < r + cfg.clearance
                ):
                    return False
        return True

    for _ in range(int(rng.integers(cfg.traps[0], cfg.traps[1] + 1))):
        for _try in range(50):
            s = float(rng.uniform(*cfg.trap_size))
            x, y = rng.uniform([0, y_lo], [W, H])
            if free(float(x), float(y), s * 0.75):
                yaw = float(rng.uniform(-math.pi, math.pi))
                c, si = math.cos(yaw), math.sin(yaw)
                pts = [
                    (-s / 2, s / 2),
                    (s / 2, s / 2),
                    (s / 2, -s / 2),
                    (-s / 2, -s / 2),
                ]  # open on -x side
                walls.append(
                    [[float(x + c * px - si * py), float(y + si * px + c * py)] for px, py in pts]
                )
                placed.append((float(x), float(y), s * 0.75))
                break
    for kind, rate in (("box", cfg.boxes), ("cyl", cfg.cylinders)):
        for _ in range(int(rng.uniform(*rate) * area / 100)):
            for _try in range(30):
                x, y = rng.uniform([0, 0], [W, H])
                if kind == "box":
                    sx, sy = rng.uniform(*cfg.box_size, size=2)
                    r = 0.5 * math.hypot(sx, sy)
                    if free(float(x), float(y), r):
                        boxes.append(
                            {
                                "center": [float(x), float(y)],
                                "size": [float(sx), float(sy)],
                                "yaw": float(rng.uniform(-math.pi, math.pi)),
                            }
                        )
                        placed.append((float(x), float(y), r))
                        break
                else:
                    r = float(rng.uniform(*cfg.cylinder_radius))
                    if free(float(x), float(y), r):
                        cylinders.append({"center": [float(x), float(y)], "radius": r})
                        placed.append((float(x), float(y), r))
                        break
    data = {
        "name": f"proc-{seed}",
        "description": f"procedural map, seed {seed}",
        "bounds": [0.0, 0.0, W, H],
        "walls": walls,
        "wall_thickness": cfg.wall_thickness,
        "boxes": boxes,
        "cylinders": cylinders,
        "pedestrians": {"count": 0, "speed": 0.8, "radius": 0.25},
        "tasks": [
            {
                "start_region": [0.3, 0.3, W - 0.3, H - 0.3],
                "goal_region": [0.3, 0.3, W - 0.3, H - 0.3],
                "min_distance": cfg.min_task_distance,
            }
        ],
    }
    return scenario_from_dict(data, f"procedural:{seed}", robot_radius)
