"""The oracle: knows the map. Training and evaluation only; deployment never calls it.

- an occupancy grid of a scenario, inflated by the robot radius (a cell is free when its
  centre is at least ``robot_radius`` from every obstacle surface, from exact geometry);
- a geodesic distance field to a goal (8-connected Dijkstra), for O(1) reward shaping and the
  A* distance of the paper's high-level reward; unreachable cells stay ``inf`` (never filled
  from neighbours: a wall must not leak distance);
- shortest paths for SPL and SNT: the grid path pulled taut by line-of-sight shortcuts
  (any-angle), and an OMPL optimal planner with path simplification; the shorter one wins.

Grid convention: cell (i, j) covers x in [x0 + j res, x0 + (j+1) res), y in [y0 + i res, ...).
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from zenav.config import ROOT, load
from zenav.sim.kernels import segment_clear
from zenav.worlds.scenario import Scenario

SQRT2 = math.sqrt(2.0)


@dataclass(frozen=True)
class OracleConfig:
    """resolution: grid cell [m]. robot_radius: inflation [m]. ompl_time_s: OMPL planning
    budget per query [s] (0 disables OMPL). ompl_planner: an OMPL optimal planner
    (RRTstar, PRMstar, BITstar, InformedRRTstar). los_step: line-of-sight sampling step as a
    fraction of a cell. snap_cells: a start/goal inside an inflated cell is moved to the
    nearest free cell within this many cells."""

    resolution: float = 0.1
    robot_radius: float = 0.2
    ompl_time_s: float = 0.3
    ompl_planner: str = "RRTstar"
    los_step: float = 0.25
    snap_cells: int = 3

    def validate(self) -> None:
        if (
            self.resolution <= 0
            or self.robot_radius < 0
            or self.ompl_time_s < 0
            or not 0 < self.los_step <= 1
        ):
            raise ValueError(
                "need resolution > 0, robot_radius >= 0, ompl_time_s >= 0, 0 < los_step <= 1"
            )


def load_oracle_config(path: str = "config/oracle.yaml") -> OracleConfig:
    return load(OracleConfig, ROOT / path)


@njit(cache=True)
def geodesic(free: np.ndarray, step: np.ndarray, seeds: np.ndarray, res: float) -> np.ndarray:
    """float64[H, W]: 8-connected Dijkstra distances over the ``free`` cells (bool[H, W], cell
    size ``res``) from every free cell with a finite ``seeds`` value, which is its starting
    distance. A move costs its length times the mean of its two cells' ``step`` (cost per
    metre); never between two blocked cells' corners. Unreached cells stay ``inf``."""
    H, W = free.shape
    dist = np.full((H, W), np.inf)
    heap = [(0.0, 0, 0)]
    heap.pop()
    for i in range(H):
        for j in range(W):
            if free[i, j] and np.isfinite(seeds[i, j]):
                dist[i, j] = seeds[i, j]
                heap.append((seeds[i, j], i, j))
    heapq.heapify(heap)
    while heap:
        d, i, j = heapq.heappop(heap)
        if d > dist[i, j]:
            continue
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                if di == 0 and dj == 0:
                    continue
                ni, nj = i + di, j + dj
                if ni < 0 or nj < 0 or ni >= H or nj >= W or not free[ni, nj]:
                    continue
                if di != 0 and dj != 0 and not (free[i + di, j] and free[i, j + dj]):
                    continue  # no corner cutting between two blocked cells
                w = res * 1.4142135623730951 if di != 0 and dj != 0 else res
                nd = d + w * 0.5 * (step[i, j] + step[ni, nj])
                if nd < dist[ni, nj]:
                    dist[ni, nj] = nd
                    heapq.heappush(heap, (nd, ni, nj))
    return dist


def _dijkstra(free: np.ndarray, gi: int, gj: int, res: float) -> np.ndarray:
    """Geodesic distances to the cell (gi, gj) at unit cost."""
    seeds = np.full(free.shape, np.inf)
    seeds[gi, gj] = 0.0
    return geodesic(free, np.ones(free.shape), seeds, res)


class Grid:
    """Inflated occupancy grid of a scenario (see the module docstring)."""

    def __init__(self, sc: Scenario, cfg: OracleConfig) -> None:
        self.cfg = cfg
        self.scenario = sc
        x0, y0, x1, y1 = sc.bounds
        self.origin = (x0, y0)
        res = cfg.resolution
        self.W = int(math.ceil((x1 - x0) / res))
        self.H = int(math.ceil((y1 - y0) / res))
        xs = x0 + (np.arange(self.W) + 0.5) * res
        ys = y0 + (np.arange(self.H) + 0.5) * res
        X, Y = np.meshgrid(xs, ys)
        pts = np.stack([X.ravel(), Y.ravel()], axis=1)
        geo = self._geo = sc.geometry()
        clear = np.concatenate(
            [geo.clearance(pts[k : k + 20000]) for k in range(0, len(pts), 20000)]
        )
        inside = (pts[:, 0] > x0) & (pts[:, 0] < x1) & (pts[:, 1] > y0) & (pts[:, 1] < y1)
        self.free = ((clear >= cfg.robot_radius) & inside).reshape(self.H, self.W)

    def cell(self, x: float, y: float) -> tuple[int, int]:
        res = self.cfg.resolution
        return int(math.floor((y - self.origin[1]) / res)), int(
            math.floor((x - self.origin[0]) / res)
        )

    def center(self, i: int, j: int) -> tuple[float, float]:
        res = self.cfg.resolution
        return self.origin[0] + (j + 0.5) * res, self.origin[1] + (i + 0.5) * res

    def snap(self, x: float, y: float) -> tuple[int, int] | None:
        """The cell of (x, y), or the nearest free cell within ``snap_cells`` (None if none)."""
        i, j = self.cell(x, y)
        if 0 <= i < self.H and 0 <= j < self.W and self.free[i, j]:
            return i, j
        best, bd = None, math.inf
        k = self.cfg.snap_cells
        for di in range(-k, k + 1):
            for dj in range(-k, k + 1):
                a, b = i + di, j + dj
                if 0 <= a < self.H and 0 <= b < self.W and self.free[a, b]:
                    cx, cy = self.center(a, b)
                    d = math.hypot(cx - x, cy - y)
                    if d < bd:
                        best, bd = (a, b), d
        return best

    def distance_field(self, gx: float, gy: float) -> DistanceField:
        """Geodesic distance [m] from every free cell to the goal (inf where unreachable)."""
        c = self.snap(gx, gy)
        field = (
            np.full((self.H, self.W), np.inf)
            if c is None
            else _dijkstra(self.free, c[0], c[1], self.cfg.resolution)
        )
        return DistanceField(self, field, (gx, gy))

    def line_of_sight(self, a: tuple[float, float], b: tuple[float, float]) -> bool:
        """Whether the robot can drive straight from a to b: the exact clearance of points along
        the segment (every ``los_step`` cells) from the scenario's geometry, so taut paths are
        not lengthened by the grid's jagged edges. (A line that enters a solid crosses one of
        its edges, where a sample lies within half a step of it: no inside test is needed.)"""
        x0, y0, x1, y1 = self.scenario.bounds
        for x, y in (a, b):
            if not (x0 <= x <= x1 and y0 <= y <= y1):
                return False
        g = self._geo
        return segment_clear(
            float(a[0]),
            float(a[1]),
            float(b[0]),
            float(b[1]),
            self.cfg.resolution * self.cfg.los_step,
            self.cfg.robot_radius - 1e-9,
            g.segments,
            g.circles,
        )


class DistanceField:
    """Distance-to-goal lookups on a grid (``value(x, y)``) and the path down the field."""

    def __init__(self, grid: Grid, field: np.ndarray, goal: tuple[float, float]) -> None:
        self.grid = grid
        self.field = field
        self.goal = goal

    def value(self, x: float, y: float) -> float:
        """Geodesic distance [m] from (x, y) to the goal; inf when unreachable. A point in an
        inflated cell (a robot touching a wall) reads its nearest free cell within snap_cells,
        plus the distance to that cell's centre."""
        g = self.grid
        i, j = g.cell(x, y)
        if 0 <= i < g.H and 0 <= j < g.W and g.free[i, j]:
            return float(self.field[i, j])
        c = g.snap(x, y)
        if c is None:
            return math.inf
        cx, cy = g.center(*c)
        return float(self.field[c]) + math.hypot(cx - x, cy - y)

    def grid_path(self, x: float, y: float) -> np.ndarray | None:
        """float64[k, 2] cell-centre path from (x, y) down the field to the goal (None if
        unreachable)."""
        c = self.grid.snap(x, y)
        if c is None or not math.isfinite(self.field[c]):
            return None
        f = self.field
        path = [c]
        H, W = f.shape
        while f[c] > 0:
            i, j = c
            best = c
            for di in (-1, 0, 1):
                for dj in (-1, 0, 1):
                    a, b = i + di, j + dj
                    if 0 <= a < H and 0 <= b < W and f[a, b] < f[best]:
                        best = (a, b)
            if best == c:
                break
            c = best
            path.append(c)
        pts = np.array([self.grid.center(*p) for p in path])
        pts[0] = (x, y)
        pts[-1] = self.goal
        return pts


def path_length(path: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum()) if len(path) > 1 else 0.0


def _pull_once(grid: Grid, path: np.ndarray) -> np.ndarray:
    out = [path[0]]
    i = 0
    n = len(path)
    while i < n - 1:
        j = n - 1
        while j > i + 1 and not grid.line_of_sight(tuple(path[i]), tuple(path[j])):
            j -= 1
        out.append(path[j])
        i = j
    return np.array(out)


def densify(path: np.ndarray, step: float) -> np.ndarray:
    pts = [path[0]]
    for a, b in zip(path[:-1], path[1:], strict=True):
        n = max(1, int(np.linalg.norm(b - a) / step))
        pts.extend(a + (b - a) * (k / n) for k in range(1, n + 1))
    return np.array(pts)


def pull_taut(grid: Grid, path: np.ndarray, rounds: int = 6) -> np.ndarray:
    """Shortcut a path by line of sight: greedy farthest-visible string pulling, then repeated
    rounds of densify-and-pull (each round can only shorten it) until it stops improving."""
    best = _pull_once(grid, path)
    for _ in range(rounds):
        cand = _pull_once(grid, densify(best, grid.cfg.resolution))
        cand_rev = _pull_once(grid, densify(best, grid.cfg.resolution)[::-1])[::-1]
        cand = min((cand, cand_rev), key=path_length)
        if path_length(cand) >= path_length(best) - 1e-6:
            break
        best = cand
    return _slide(grid, best)


def _slide(grid: Grid, path: np.ndarray, sweeps: int = 60) -> np.ndarray:
    """Elastic tightening: move each interior vertex toward its neighbours' midpoint while both
    of its segments stay in line of sight (a taut string settles onto the obstacles' corners);
    then pull again. Only ever shortens the path."""
    p = densify(path, 4 * grid.cfg.resolution)
    if len(p) < 3:
        return path
    for _ in range(sweeps):
        moved = False
        for i in range(1, len(p) - 1):
            mid = 0.5 * (p[i - 1] + p[i + 1])
            for a in (1.0, 0.5, 0.25, 0.1):
                c = p[i] + a * (mid - p[i])
                if np.allclose(c, p[i]):
                    break
                if grid.line_of_sight(tuple(p[i - 1]), tuple(c)) and grid.line_of_sight(
                    tuple(c), tuple(p[i + 1])
                ):
                    p[i] = c
                    moved = True
                    break
        if not moved:
            break
    out = _pull_once(grid, p)
    return out if path_length(out) < path_length(path) else path


def ompl_path(
    grid: Grid, start: tuple[float, float], goal: tuple[float, float]
) -> np.ndarray | None:
    """An OMPL optimal-planner path (simplified), or None if none found in the budget."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    cfg = grid.cfg
    ou.setLogLevel(ou.LOG_NONE)
    sp = ob.RealVectorStateSpace(2)
    b = ob.RealVectorBounds(2)
    x0, y0, x1, y1 = grid.scenario.bounds
    b.setLow(0, x0)
    b.setLow(1, y0)
    b.setHigh(0, x1)
    b.setHigh(1, y1)
    sp.setBounds(b)
    ss = og.SimpleSetup(sp)
    free, ox, oy, res = grid.free, grid.origin[0], grid.origin[1], cfg.resolution
    H, W = free.shape

    def valid(s: object) -> bool:  # cheap: one lookup in the precomputed inflated grid
        j = int((s[0] - ox) / res)  # type: ignore[index]
        i = int((s[1] - oy) / res)  # type: ignore[index]
        return 0 <= i < H and 0 <= j < W and bool(free[i, j])

    ss.setStateValidityChecker(valid)
    si = ss.getSpaceInformation()
    si.setStateValidityCheckingResolution(cfg.resolution * cfg.los_step / max(x1 - x0, y1 - y0))
    s, g = sp.allocState(), sp.allocState()
    s[0], s[1] = start
    g[0], g[1] = goal
    ss.setStartAndGoalStates(s, g)
    ss.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    ss.setPlanner(getattr(og, cfg.ompl_planner)(si))
    if not ss.solve(cfg.ompl_time_s) or not ss.haveExactSolutionPath():
        return None
    ss.simplifySolution()
    p = ss.getSolutionPath()
    return np.array([[p.getState(k)[0], p.getState(k)[1]] for k in range(p.getStateCount())])


@dataclass(frozen=True)
class ShortestPath:
    """astar_length: grid (8-connected) geodesic length [m]; length: the best any-angle/OMPL
    length [m]; path float64[k, 2]; method: which won ("taut-grid" or "ompl")."""

    astar_length: float
    length: float
    path: np.ndarray
    method: str

    @property
    def reachable(self) -> bool:
        return math.isfinite(self.length)


class Oracle:
    """Grids per scenario (cached) and shortest-path queries."""

    def __init__(self, cfg: OracleConfig | None = None) -> None:
        self.cfg = cfg or OracleConfig()
        self._grids: dict[tuple[str, str], Grid] = {}

    def grid(self, sc: Scenario) -> Grid:
        """The inflated grid of ``sc`` (built once per scenario name and source)."""
        key = (sc.name, sc.source)
        g = self._grids.get(key)
        if g is None or g.scenario != sc:
            g = self._grids[key] = Grid(sc, self.cfg)
        return g

    def shortest(
        self, sc: Scenario, start: tuple[float, float], goal: tuple[float, float]
    ) -> ShortestPath:
        grid = self.grid(sc)
        field = grid.distance_field(*goal)
        gp = field.grid_path(*start)
        if gp is None:
            return ShortestPath(math.inf, math.inf, np.zeros((0, 2)), "unreachable")
        astar = field.value(*start)
        best = pull_taut(grid, gp)
        method = "taut-grid"
        if self.cfg.ompl_time_s > 0:
            op = ompl_path(grid, start, goal)
            if op is not None and path_length(op) < path_length(best):
                best, method = op, "ompl"
        return ShortestPath(float(astar), path_length(best), best, method)
