"""Scenario files: the world as data, read by every backend, the oracle and the plots.

Format (DESIGN, extended)::

    name: home2
    bounds: [0, 0, 16, 12]            # xmin, ymin, xmax, ymax [m]
    walls:                            # polylines; consecutive points are wall segments [m]
      - [[0, 0], [16, 0], [16, 12], [0, 12], [0, 0]]
    wall_thickness: 0.1               # [m]
    boxes:                            # furniture: centre [m], size (length x, width y) [m], yaw [rad]
      - {center: [3, 3], size: [1.2, 0.6], yaw: 0}
    cylinders:                        # centre [m], radius [m]
      - {center: [10, 6], radius: 0.3}
    pedestrians:                      # social-force pedestrians
      count: 0
      speed: 0.8                      # desired speed [m/s]
      radius: 0.25                    # [m]
      mode: random                    # random goals | routes (waypoints) | cross (the robot's path)
      routes: []                      # lists of waypoints [[x, y], ...], assigned round robin
    tasks:                            # fixed pairs, or regions to sample from with a seed
      - {start: [2, 2, 0], goal: [14, 10]}
      - {start_region: [1, 1, 4, 4], goal_region: [10, 8, 15, 11], min_distance: 10}

Every problem (unknown key, wrong shape, a start inside an obstacle, a task outside the bounds)
is a :class:`~zenav.errors.ScenarioError` naming the file, the field and the reason.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Literal

import numpy as np

from zenav.config import ROOT, from_dict, read_yaml
from zenav.errors import ScenarioError

SCENARIO_DIR = ROOT / "config" / "scenarios"

Vec2 = tuple[float, float]


@dataclass(frozen=True)
class Box:
    """Rectangular furniture: center [m], size (x extent, y extent) [m], yaw [rad]."""

    center: Vec2
    size: Vec2
    yaw: float = 0.0

    def validate(self) -> None:
        if min(self.size) <= 0:
            raise ValueError("size must be positive")


@dataclass(frozen=True)
class Cylinder:
    """Round obstacle: center [m], radius [m]."""

    center: Vec2
    radius: float

    def validate(self) -> None:
        if self.radius <= 0:
            raise ValueError("radius must be positive")


@dataclass(frozen=True)
class Pedestrians:
    """Social-force pedestrians of a scenario.

    count: how many; speed: desired speed [m/s]; radius [m].
    mode: "random" (walk to random free points), "routes" (follow ``routes`` back and forth),
    "cross" (walk back and forth across the robot's start-goal line).
    routes: waypoint lists [[x, y], ...] for mode "routes", assigned round robin.
    in_sight: mode "random" only: each waypoint is drawn in sight of the one before, so every
    leg runs in the open, and the loop is walked out and back (a social-force pedestrian walks
    straight at its waypoint, and one behind a wall pins it there: docs/results.md); false:
    the waypoints are free points drawn independently.
    """

    count: int = 0
    speed: float = 0.8
    radius: float = 0.25
    mode: Literal["random", "routes", "cross"] = "random"
    routes: list[list[Vec2]] = field(default_factory=list)
    in_sight: bool = False

    def validate(self) -> None:
        if self.count < 0:
            raise ValueError("count must be >= 0")
        if self.speed < 0 or self.radius <= 0:
            raise ValueError("speed must be >= 0 and radius > 0")
        if self.mode == "routes" and self.count > 0 and not self.routes:
            raise ValueError("mode 'routes' needs at least one route")
        if self.in_sight and self.mode != "random":
            raise ValueError(f"in_sight applies to mode 'random' only, not {self.mode!r}")
        for r in self.routes:
            if len(r) < 2:
                raise ValueError("a route needs at least two waypoints")

    def describe(self) -> str:
        """How many walk and how, in words: "23 pedestrians on random loops in sight"."""
        how = {
            "random": "on random loops in sight" if self.in_sight else "on random loops",
            "routes": "on given routes",
            "cross": "crossing the robot's path",
        }[self.mode]
        return f"{self.count} pedestrians {how}" if self.count else "no pedestrians"


@dataclass(frozen=True)
class Task:
    """A navigation task: a fixed start pose (x, y, yaw) and goal (x, y) [m, rad], or regions
    (xmin, ymin, xmax, ymax) to sample them from, with a minimum start-goal distance [m]."""

    start: tuple[float, float, float] | None = None
    goal: Vec2 | None = None
    start_region: tuple[float, float, float, float] | None = None
    goal_region: tuple[float, float, float, float] | None = None
    min_distance: float = 0.0

    def validate(self) -> None:
        if (self.start is None) == (self.start_region is None):
            raise ValueError("give exactly one of start and start_region")
        if (self.goal is None) == (self.goal_region is None):
            raise ValueError("give exactly one of goal and goal_region")
        for r in (self.start_region, self.goal_region):
            if r is not None and (r[2] <= r[0] or r[3] <= r[1]):
                raise ValueError(
                    "a region is [xmin, ymin, xmax, ymax] with xmax > xmin, ymax > ymin"
                )


@dataclass(frozen=True)
class Scenario:
    """A world: static geometry, pedestrians and navigation tasks (see the module docstring)."""

    name: str
    bounds: tuple[float, float, float, float]
    walls: list[list[Vec2]] = field(default_factory=list)
    wall_thickness: float = 0.1
    boxes: list[Box] = field(default_factory=list)
    cylinders: list[Cylinder] = field(default_factory=list)
    pedestrians: Pedestrians = field(default_factory=Pedestrians)
    tasks: list[Task] = field(default_factory=list)
    description: str = ""
    source: str = ""

    def validate(self) -> None:
        x0, y0, x1, y1 = self.bounds
        if x1 <= x0 or y1 <= y0:
            raise ValueError(
                "bounds must be [xmin, ymin, xmax, ymax] with xmax > xmin, ymax > ymin"
            )
        if self.wall_thickness <= 0:
            raise ValueError("wall_thickness must be positive")

    def with_pedestrians(self, count: int | None = None, speed: float | None = None) -> Scenario:
        """A copy with the pedestrian count and/or desired speed overridden."""
        p = self.pedestrians
        p = replace(
            p, count=p.count if count is None else count, speed=p.speed if speed is None else speed
        )
        return replace(self, pedestrians=p)

    def geometry(self) -> Geometry:
        return compile_geometry(self)


@dataclass(frozen=True)
class Geometry:
    """Static geometry compiled for ray casting and collision checks.

    segments: float64[S, 4] (x1, y1, x2, y2) [m], the outlines of walls (as thin rectangles)
    and boxes. circles: float64[C, 3] (x, y, r) [m]. Both backends use exactly these shapes.
    """

    segments: np.ndarray
    circles: np.ndarray
    bounds: tuple[float, float, float, float]

    def clearance(self, points: np.ndarray) -> np.ndarray:
        """Distance [m] from each point float[k, 2] to the nearest obstacle surface (0 inside)."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        d = np.full(len(pts), np.inf)
        if len(self.segments):
            a = self.segments[None, :, :2]
            b = self.segments[None, :, 2:]
            p = pts[:, None, :]
            ab = b - a
            t = np.clip(((p - a) * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-12), 0, 1)
            q = a + t[..., None] * ab
            d = np.minimum(d, np.linalg.norm(p - q, axis=-1).min(1))
        if len(self.circles):
            c = self.circles
            dc = np.linalg.norm(pts[:, None, :] - c[None, :, :2], axis=-1) - c[None, :, 2]
            d = np.minimum(d, np.maximum(dc, 0).min(1))
        inside = self.inside_solid(pts)
        d[inside] = 0.0
        return d

    def inside_solid(self, points: np.ndarray) -> np.ndarray:
        """Whether each point lies inside a wall rectangle, box or cylinder."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        inside = np.zeros(len(pts), dtype=bool)
        if len(self.segments):
            inside |= _in_convex(pts, self.quads).any(1)
        if len(self.circles):
            dc = np.linalg.norm(pts[:, None, :] - self.circles[None, :, :2], axis=-1)
            inside |= (dc < self.circles[None, :, 2]).any(1)
        return inside

    @property
    def quads(self) -> np.ndarray:
        """float64[Q, 4, 2]: every rectangle (wall piece or box) as its 4 corners."""
        return self.segments.reshape(-1, 4, 4)[:, :, :2]


def _in_convex(pts: np.ndarray, quads: np.ndarray) -> np.ndarray:
    """bool[k, Q]: points float[k, 2] strictly inside each convex polygon float[Q, m, 2]
    (corners in order, either orientation)."""
    nxt = np.roll(quads, -1, axis=1)
    e = (nxt - quads)[None]  # [1, Q, m, 2]
    rel = pts[:, None, None, :] - quads[None]  # [k, Q, m, 2]
    cross = e[..., 0] * rel[..., 1] - e[..., 1] * rel[..., 0]
    return (cross > 0).all(-1) | (cross < 0).all(-1)


def _rect(cx: float, cy: float, lx: float, ly: float, yaw: float) -> list[tuple[float, float]]:
    c, s = math.cos(yaw), math.sin(yaw)
    pts = []
    for dx, dy in ((-lx / 2, -ly / 2), (lx / 2, -ly / 2), (lx / 2, ly / 2), (-lx / 2, ly / 2)):
        pts.append((cx + c * dx - s * dy, cy + s * dx + c * dy))
    return pts


def wall_rects(sc: Scenario) -> list[tuple[float, float, float, float, float]]:
    """Each wall segment as a rectangle (cx, cy, length, thickness, yaw), extended by half the
    thickness at both ends so that corners close."""
    out = []
    t = sc.wall_thickness
    for line in sc.walls:
        for (x1, y1), (x2, y2) in itertools.pairwise(line):
            length = math.hypot(x2 - x1, y2 - y1)
            if length <= 0:
                continue
            out.append(((x1 + x2) / 2, (y1 + y2) / 2, length + t, t, math.atan2(y2 - y1, x2 - x1)))
    return out


def compile_geometry(sc: Scenario) -> Geometry:
    rects = [
        *wall_rects(sc),
        *((b.center[0], b.center[1], b.size[0], b.size[1], b.yaw) for b in sc.boxes),
    ]
    segs = []
    for r in rects:
        pts = _rect(*r)
        for i in range(4):
            segs.append((*pts[i], *pts[(i + 1) % 4]))
    segments = np.array(segs, dtype=np.float64).reshape(-1, 4)
    circles = np.array(
        [(c.center[0], c.center[1], c.radius) for c in sc.cylinders], dtype=np.float64
    ).reshape(-1, 3)
    return Geometry(segments, circles, sc.bounds)


def check_tasks(sc: Scenario, robot_radius: float) -> None:
    """Refuse tasks outside the bounds or with a start/goal inside (or touching) an obstacle."""
    g = sc.geometry()
    x0, y0, x1, y1 = sc.bounds
    for i, t in enumerate(sc.tasks):
        for name, pt in (("start", t.start), ("goal", t.goal)):
            if pt is None:
                continue
            x, y = pt[0], pt[1]
            fld = f"tasks[{i}].{name}"
            if not (x0 <= x <= x1 and y0 <= y <= y1):
                raise ScenarioError(
                    sc.source, fld, f"({x}, {y}) lies outside bounds {list(sc.bounds)}"
                )
            if g.clearance(np.array([[x, y]]))[0] < robot_radius:
                raise ScenarioError(
                    sc.source,
                    fld,
                    f"({x}, {y}) is inside an obstacle or closer than the robot radius {robot_radius} m",
                )
        for name, r in (("start_region", t.start_region), ("goal_region", t.goal_region)):
            if r is None:
                continue
            if r[0] < x0 or r[1] < y0 or r[2] > x1 or r[3] > y1:
                raise ScenarioError(
                    sc.source,
                    f"tasks[{i}].{name}",
                    f"{list(r)} is not inside bounds {list(sc.bounds)}",
                )


WORLDS_DIR = ROOT / "config" / "worlds"


def generated(name: str) -> tuple[str, int] | None:
    """``(generator, seed)`` for a generated scenario name (``procedural:3000000``: the map of
    seed 3000000 from the generator config ``config/worlds/procedural.yaml``), else None."""
    head, sep, tail = name.partition(":")
    if not sep or "/" in name or not head.isidentifier():
        return None
    if Path(name).suffix in (".yaml", ".yml") or Path(name).exists():
        return None  # a file whose name has a colon
    if not tail.isdigit():
        raise ScenarioError(name, "", "a generated scenario is GENERATOR:SEED, SEED a whole number")
    return head, int(tail)


def episode_scenario(name: str, index: int) -> str:
    """The scenario of an evaluation's episode ``index``: the same scene for a file or a
    shipped name; for a generated name, the map ``index`` places after it (each episode of
    ``procedural:3000000`` a new held-out map, as each episode gets a new seed)."""
    g = generated(str(name))
    return f"{g[0]}:{g[1] + index}" if g else str(name)


def resolve(name_or_path: str | Path) -> Path:
    """A shipped scenario name (``home2``) or a file path -> the file; a generated name
    (``procedural:SEED``) -> its generator's config file."""
    s = str(name_or_path)
    p = Path(s)
    if p.suffix in (".yaml", ".yml") or p.exists():
        return p
    g = generated(s)
    if g:
        cfg = WORLDS_DIR / f"{g[0]}.yaml"
        if not cfg.exists():
            known = ", ".join(sorted(f.stem for f in WORLDS_DIR.glob("*.yaml")))
            raise ScenarioError(s, "", f"no generator config {g[0]!r} (config/worlds: {known})")
        return cfg
    cand = SCENARIO_DIR / f"{s}.yaml"
    if cand.exists():
        return cand
    names = ", ".join(shipped())
    raise ScenarioError(
        s, "", f"no such scenario file or shipped name (shipped: {names}; or GENERATOR:SEED)"
    )


def shipped() -> list[str]:
    """Names of the shipped scenarios."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))


def load_scenario(name_or_path: str | Path, robot_radius: float | None = None) -> Scenario:
    """Load, validate and check a scenario (tasks against the robot radius, default the sim
    robot's); a generated name (``procedural:SEED``) gives that generator's map of that seed."""
    path = resolve(name_or_path)
    if robot_radius is None:
        from zenav.sim.robot import load_robot

        robot_radius = load_robot("sim").radius
    g = generated(str(name_or_path))
    if g:  # resolve() gave its generator's config
        from zenav.worlds.procedural import generate, load_procedural_config

        cfg = load_procedural_config(str(path.relative_to(ROOT)))
        return replace(generate(g[1], cfg, robot_radius), name=str(name_or_path))
    data = read_yaml(path, ScenarioError)
    if isinstance(data, dict):
        data = {**data, "source": str(path)}
    sc = from_dict(Scenario, data, str(path), "", ScenarioError)
    check_tasks(sc, robot_radius)
    return sc


def scenario_from_dict(
    data: dict, source: str = "<generated>", robot_radius: float = 0.0
) -> Scenario:
    """Build and check a scenario from plain data (the procedural generator uses this)."""
    sc = from_dict(Scenario, {**data, "source": source}, source, "", ScenarioError)
    check_tasks(sc, robot_radius)
    return sc


def sample_task(
    sc: Scenario,
    rng: np.random.Generator,
    robot_radius: float,
    margin: float,
    index: int | None = None,
    max_tries: int = 2000,
) -> tuple[np.ndarray, np.ndarray]:
    """A start pose (x, y, yaw) and goal (x, y): task ``index`` or one drawn with ``rng``.

    Region tasks draw points with clearance >= robot_radius + margin and at least
    ``min_distance`` apart.
    """
    if not sc.tasks:
        raise ScenarioError(sc.source, "tasks", "the scenario has no tasks")
    i = int(rng.integers(len(sc.tasks))) if index is None else index
    if not 0 <= i < len(sc.tasks):
        raise ScenarioError(sc.source, "tasks", f"no task {i} (has {len(sc.tasks)})")
    t = sc.tasks[i]
    g = sc.geometry()
    need = robot_radius + margin

    def draw(region: tuple[float, float, float, float]) -> np.ndarray:
        for _ in range(max_tries):
            p = rng.uniform(region[:2], region[2:])
            if g.clearance(p[None])[0] >= need:
                return p
        raise ScenarioError(
            sc.source, f"tasks[{i}]", f"no free point found in region {list(region)}"
        )

    for _ in range(max_tries):
        if t.start is not None:
            start = np.array(t.start, dtype=np.float64)
        else:
            assert t.start_region is not None
            xy = draw(t.start_region)
            start = np.array([xy[0], xy[1], rng.uniform(-math.pi, math.pi)])
        goal = np.array(t.goal, dtype=np.float64) if t.goal is not None else draw(t.goal_region)  # type: ignore[arg-type]
        if np.hypot(*(goal - start[:2])) >= t.min_distance:
            return start, goal
        if t.start is not None and t.goal is not None:
            break
    raise ScenarioError(
        sc.source, f"tasks[{i}].min_distance", f"cannot draw a pair {t.min_distance} m apart"
    )
