"""Perception core: scan adapter, LOMap, sub-goal sectors and mask, obstacle encoding,
congestion. Pure numpy/numba, no bus.

Frames: robot frame, x forward, y left, bearings counter-clockwise from x [rad]. The policy's
lidar geometry is fixed by config (paper: 1080 beams over 360 deg, 0.3-6 m).

LOMap grid: ``uint8[H, W]``, robot at the centre cell, row index grows *forward* (+x) and
column index grows to the *left* (+y): cell (i, j) centre = ((i - H/2 + 0.5) res,
(j - W/2 + 0.5) res). 0 free, 1 occupied, 2 unknown.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from zenav.config import ROOT, load

if TYPE_CHECKING:
    from zenav.sim.robot import RobotProfile

FREE, OCCUPIED, UNKNOWN = 0, 1, 2


@dataclass(frozen=True)
class PerceptionConfig:
    """Perception parameters.

    beams, angle_min, range_min, range_max: the policy's lidar geometry (paper: 1080, -pi,
    0.3 m, 6 m). max_invalid_fraction: a scan with more NaN beams is flagged ``degraded``.
    lomap_size: cells per side; lomap_resolution: cell size [m] (size * res = 2 * range_max by
    default: the map covers the lidar's reach). lomap_step: ray-march step as a fraction of a
    cell. sector_distance_bins, sector_angle_bins: the high-level action grid (paper: 15 x 15).
    robot_radius [m], sector_margin [m]: a sector is allowed when its point is this clear.
    path_margin [m]: ... and its straight path is clear by robot_radius + this.
    pool: beams per min-pooled value (paper: 30 -> 36 values). safe_distance d_s [m] (paper: 3).
    congestion_alpha, congestion_beta, update_min, update_max: d_u = clip(alpha C + beta,
    min, max) (paper: 0.25, 0.25, 0.5, 2).
    """

    beams: int = 1080
    angle_min: float = -math.pi
    range_min: float = 0.3
    range_max: float = 6.0
    max_invalid_fraction: float = 0.2
    lomap_size: int = 48
    lomap_resolution: float = 0.25
    lomap_step: float = 0.5
    sector_distance_bins: int = 15
    sector_angle_bins: int = 15
    robot_radius: float = 0.2
    sector_margin: float = 0.1
    path_margin: float = 0.0
    pool: int = 30
    safe_distance: float = 3.0
    congestion_alpha: float = 0.25
    congestion_beta: float = 0.25
    update_min: float = 0.5
    update_max: float = 2.0

    def validate(self) -> None:
        if self.beams % self.pool:
            raise ValueError("beams must be a multiple of pool")
        if self.range_max <= self.range_min or self.lomap_size < 4 or self.lomap_resolution <= 0:
            raise ValueError("need range_max > range_min, lomap_size >= 4, lomap_resolution > 0")
        if not 1.0 < self.safe_distance < self.range_max:
            raise ValueError(
                "safe_distance must exceed 1 m (it is a logarithm's base) and stay below "
                "range_max (obstacles are what the lidar sees)"
            )

    @property
    def increment(self) -> float:
        return 2 * math.pi / self.beams

    def angles(self) -> np.ndarray:
        """float64[beams] bearings of the policy's beams [rad]."""
        return self.angle_min + np.arange(self.beams) * self.increment

    @property
    def sectors(self) -> int:
        return self.sector_distance_bins * self.sector_angle_bins


def load_perception_config(path: str = "config/perception.yaml") -> PerceptionConfig:
    return load(PerceptionConfig, ROOT / path)


# -- scan adapter ----------------------------------------------------------------------------


def adapt_scan_msg(scan: Any, cfg: PerceptionConfig) -> tuple[np.ndarray, float]:
    """:func:`adapt_scan` of a ``Scan`` message (anything with its geometry fields)."""
    return adapt_scan(
        scan.ranges, scan.angle_min, scan.angle_increment, scan.range_min, scan.range_max, cfg
    )


@functools.lru_cache(maxsize=16)
def _source_beams(
    n: int, angle_min: float, angle_increment: float, cfg: PerceptionConfig
) -> tuple[np.ndarray, np.ndarray | None]:
    """For each policy beam, the source beam nearest by bearing: (int64[beams] index, bool[beams]
    whether the source covers that bearing, or None when it covers the full circle). A driver's
    geometry never changes, so this is computed once per geometry."""
    rel = np.mod(cfg.angles() - angle_min, 2 * math.pi)
    idx = np.rint(rel / angle_increment).astype(np.int64)
    if n * angle_increment >= 2 * math.pi - 1e-6:
        idx %= n
        idx.setflags(write=False)
        return idx, None
    inside = idx < n
    idx = np.where(inside, idx, 0)
    inside.setflags(write=False)
    idx.setflags(write=False)
    return idx, inside


def adapt_scan(
    ranges: np.ndarray,
    angle_min: float,
    angle_increment: float,
    range_min: float,
    range_max: float,
    cfg: PerceptionConfig,
) -> tuple[np.ndarray, float]:
    """Resample any planar scan to the policy's geometry.

    Each policy beam takes the nearest source beam by bearing (none when the source does not
    cover that bearing). Source ``inf`` or > its range_max -> ``inf`` (no return); ``NaN``, 0 or
    < its range_min (``-inf`` too) -> ``NaN`` (unknown); returns nearer than the policy's
    range_min read range_min, farther than its range_max read ``inf``.

    Every scan of every tick passes here, in the services and in-process: it is a handful of
    whole-array operations (each costs a waking process microseconds), the resampling table
    computed once per source geometry.

    Returns:
        (float32[cfg.beams] ranges, fraction of policy beams that are unknown).
    """
    src = np.asarray(ranges)
    idx, inside = _source_beams(len(src), float(angle_min), float(angle_increment), cfg)
    r = src[idx].astype(np.float64)
    with np.errstate(invalid="ignore"):
        unknown = r < range_min  # NaN compares false and stays NaN below
        far = r > min(range_max, cfg.range_max)
        out = np.maximum(r, cfg.range_min)
    out[far] = np.inf
    out[unknown] = np.nan
    if inside is not None:
        out[~inside] = np.nan
    out32 = out.astype(np.float32)
    return out32, float(np.isnan(out32).mean())


def finite_ranges(ranges: np.ndarray, cfg: PerceptionConfig) -> np.ndarray:
    """Ranges for geometry: no return (inf) and unknown (NaN) read as range_max."""
    r = np.asarray(ranges, dtype=np.float64)
    return np.where(np.isfinite(r), r, cfg.range_max)


# -- LOMap -----------------------------------------------------------------------------------


class RayTable:
    """The cells each policy beam marches through, precomputed once: the geometry is fixed, so
    a scan's LOMap is a few array operations (no JIT, which costs a service ~60 MB of LLVM).

    Beam b visits, at ray-march distance t_k (the running sum of the step, as a loop would add
    it), the cell ``flat[b, k]``; ``inside[b, k]`` until the ray first leaves the map."""

    def __init__(self, cfg: PerceptionConfig) -> None:
        self.size, self.res, self.rmax = cfg.lomap_size, cfg.lomap_resolution, cfg.range_max
        step = self.res * cfg.lomap_step
        n = int(math.ceil(cfg.range_max / step)) + 1
        self.t = np.zeros(n)
        self.t[1:] = np.add.accumulate(np.full(n - 1, step))
        ang = cfg.angles()
        self.cos, self.sin = np.cos(ang), np.sin(ang)
        x, y = self.cos[:, None] * self.t[None, :], self.sin[:, None] * self.t[None, :]
        i, j = lomap_cells(x, y, self.size, self.res)
        inb = (i >= 0) & (j >= 0) & (i < self.size) & (j < self.size)
        self.inside = np.logical_and.accumulate(inb, axis=1)
        self.flat = np.where(self.inside, i * self.size + j, 0)

    def lomap(self, ranges: np.ndarray) -> np.ndarray:
        """uint8[H, W]: cells a beam passed before its return FREE, return cells OCCUPIED,
        the rest UNKNOWN; unknown (NaN) beams mark nothing, no-return (inf) beams run to
        range_max."""
        r = np.asarray(ranges, np.float64)
        out = np.full(self.size * self.size, UNKNOWN, dtype=np.uint8)
        reach = np.where(np.isfinite(r), r, self.rmax)
        passed = self.inside & ~np.isnan(r)[:, None] & (self.t[None, :] < reach[:, None])
        out[self.flat[passed]] = FREE
        hit = np.isfinite(r)
        i, j = lomap_cells(self.cos[hit] * r[hit], self.sin[hit] * r[hit], self.size, self.res)
        ok = (i >= 0) & (j >= 0) & (i < self.size) & (j < self.size)
        out[i[ok] * self.size + j[ok]] = OCCUPIED
        return out.reshape(self.size, self.size)


def build_lomap(ranges: np.ndarray, cfg: PerceptionConfig) -> np.ndarray:
    """uint8[H, W] egocentric LOMap from policy-geometry ranges (ray tracing each beam)."""
    return RayTable(cfg).lomap(ranges)


class LoMapHistory:
    """The LOMaps at the last ``depth`` high-level decisions, newest first (the paper's map of
    now and of the previous three steps). Before ``depth`` decisions, the oldest map repeats."""

    def __init__(self, depth: int = 4) -> None:
        self.depth = depth
        self._maps: list[np.ndarray] = []

    def reset(self) -> None:
        self._maps = []

    def push(self, lomap: np.ndarray) -> np.ndarray:
        """Record the map of a new decision; return the stack uint8[depth, H, W]."""
        self._maps.insert(0, lomap)
        del self._maps[self.depth :]
        return self.stack()

    def stack(self, current: np.ndarray | None = None) -> np.ndarray:
        maps = list(self._maps) if current is None else [current, *self._maps[: self.depth - 1]]
        if not maps:
            raise ValueError("no LOMap yet")
        while len(maps) < self.depth:
            maps.append(maps[-1])
        return np.stack(maps)


# -- sub-goal sectors ------------------------------------------------------------------------


def sector_polar(cfg: PerceptionConfig) -> np.ndarray:
    """float64[225, 2] (d [m], theta [rad]) of each sector's sub-goal point (its centre).

    Sector index = distance_bin * angle_bins + angle_bin; distance bins split
    [range_min, range_max], angle bins split [-pi, pi).
    """
    dd = (cfg.range_max - cfg.range_min) / cfg.sector_distance_bins
    da = 2 * math.pi / cfg.sector_angle_bins
    d = cfg.range_min + (np.arange(cfg.sector_distance_bins) + 0.5) * dd
    a = -math.pi + (np.arange(cfg.sector_angle_bins) + 0.5) * da
    D, A = np.meshgrid(d, a, indexing="ij")
    return np.stack([D.ravel(), A.ravel()], axis=1)


def polar_to_sector(d: float, theta: float, cfg: PerceptionConfig) -> int:
    """The sector containing the robot-frame polar point (d, theta) (d clipped into range)."""
    dd = (cfg.range_max - cfg.range_min) / cfg.sector_distance_bins
    k = int(np.clip((d - cfg.range_min) // dd, 0, cfg.sector_distance_bins - 1))
    a = (theta + math.pi) % (2 * math.pi)
    j = int(min(a // (2 * math.pi / cfg.sector_angle_bins), cfg.sector_angle_bins - 1))
    return k * cfg.sector_angle_bins + j


class SectorTable:
    """Which return blocks which sub-goal sector, precomputed once: the beams and the sector
    points are fixed, so a return at range r on beam b blocks sector s exactly when r falls
    in an interval of that pair, and a scan's mask is a few array operations.

    Sector s (point P at distance d) is blocked by a return H within ``point_clear`` of P, or
    within ``path_clear`` of the straight path [0, P]. Along beam b (unit vector u) the first
    holds for r in (lo, hi), the roots of |r u - P| = point_clear; the second for r in
    [0, R), where R is where the ray leaves the capsule of radius path_clear around the path
    (it starts inside, at the robot). A return nearer than path_clear blocks every sector; the
    table keeps only the (sector, beam) pairs a farther return can block."""

    def __init__(self, cfg: PerceptionConfig, polar: np.ndarray) -> None:
        pc, c = cfg.robot_radius + cfg.sector_margin, cfg.robot_radius + cfg.path_margin
        d = polar[:, 0][:, None]  # [S, 1]
        ang = cfg.angles()[None, :]  # [1, B]
        rel = ang - polar[:, 1][:, None]
        alpha, beta = np.cos(rel), np.abs(np.sin(rel))  # along and across the path, per r
        # the capsule: through its side (r beta = c) before the path's end (r alpha = d), else
        # out of the end disc; a beam pointing away leaves the robot's own disc at r = c
        with np.errstate(divide="ignore", invalid="ignore"):
            side = np.where(beta > 0, c / beta, np.inf)
            end = alpha * d + np.sqrt(np.maximum(alpha * alpha * d * d - d * d + c * c, 0.0))
            exit_r = np.where(alpha <= 0, c, np.where(side * alpha < d, side, end))
        m = alpha * d  # u . P
        disc = m * m - d * d + pc * pc
        root = np.sqrt(np.maximum(disc, 0.0))
        lo = np.where(disc > 0, m - root, np.inf)
        hi = np.where(disc > 0, m + root, -np.inf)
        # returns are at least range_min away (the scan adapter's contract; nearer ones read
        # range_min here too), and one nearer than path_clear blocks everything: only the
        # pairs a return beyond both can block are kept (about a fifth of all)
        self.floor = max(c, cfg.range_min)
        keep = (exit_r > self.floor) | ((hi > self.floor) & (lo < cfg.range_max))
        self.sector, self.beam = np.nonzero(keep)
        self.exit, self.lo, self.hi = exit_r[keep], lo[keep], hi[keep]
        self.near, self.range_min = c, cfg.range_min
        self.dist = polar[:, 0].copy()
        # the beam through each point, which must have seen that far
        self.through = (
            np.rint(np.mod(polar[:, 1] - cfg.angle_min, 2 * math.pi) / cfg.increment).astype(int)
            % cfg.beams
        )

    def mask(self, ranges: np.ndarray) -> np.ndarray:
        """bool[S] allowed sectors of policy-geometry ranges (NaN unknown, inf no return)."""
        r = np.maximum(np.asarray(ranges, np.float64), self.range_min)  # NaN stays NaN
        out = r[self.through] >= self.dist  # seen that far (NaN: unknown, compares false)
        if self.floor > self.range_min and (r < self.near).any():
            return np.zeros_like(out)  # within path_clear of the robot: every path passes it
        rp = r[self.beam]  # no return (inf) and unknown (NaN) fall in no interval
        blocked = (rp < self.exit) | ((rp > self.lo) & (rp < self.hi))
        out[self.sector[blocked]] = False
        return out


def sector_mask(
    ranges: np.ndarray, cfg: PerceptionConfig, polar: np.ndarray | None = None
) -> np.ndarray:
    """bool[225]: sectors whose sub-goal point is observed free, clear of every scan return by
    robot_radius + sector_margin, and reachable along a straight line clear by robot_radius +
    path_margin.

    ``ranges`` in the policy's geometry (:func:`adapt_scan`: returns at least range_min away).
    Unknown (NaN) beams block the sectors behind them: a sub-goal must lie in observed space.
    (:class:`SectorTable`: kept per config for the standard sectors, built for others;
    :class:`Perception` keeps its own.)
    """
    table = _sector_table(cfg) if polar is None else SectorTable(cfg, polar)
    return table.mask(ranges)


@functools.lru_cache(maxsize=4)
def _sector_table(cfg: PerceptionConfig) -> SectorTable:
    return SectorTable(cfg, sector_polar(cfg))


# -- obstacle encoding and congestion --------------------------------------------------------


@functools.cache
def _pool_tables(cfg: PerceptionConfig) -> tuple[np.ndarray, np.ndarray]:
    """(int64[36] first beam of each pooled block, float64[beams] beam bearings)."""
    first, ang = np.arange(0, cfg.beams, cfg.pool), cfg.angles()
    first.setflags(write=False)
    ang.setflags(write=False)
    return first, ang


def min_pool(ranges: np.ndarray, cfg: PerceptionConfig) -> tuple[np.ndarray, np.ndarray]:
    """Min-pool 1080 -> 36: (float32[36] ranges [m], float64[36] bearing of each minimum [rad]).

    No return (inf) and unknown (NaN) read range_max, so a block with nothing in range reads
    range_max (an unknown block is flagged through the scan's invalid fraction); the bearing is
    that of the block's first nearest beam. A block at range_max is never an obstacle (d_s is
    below range_max), so which of its beams gives the bearing does not matter.
    """
    first, ang = _pool_tables(cfg)
    r = np.fmin(np.asarray(ranges, np.float64), cfg.range_max)  # NaN and inf -> range_max
    k = r.reshape(-1, cfg.pool).argmin(axis=1) + first
    return r[k].astype(np.float32), ang[k]


def obstacle_list(pooled: np.ndarray, bearings: np.ndarray, cfg: PerceptionConfig) -> np.ndarray:
    """float32[k, 2] pooled obstacles closer than d_s as (d, theta), sorted by threat ascending:
    farthest first, nearest last; equal distances by theta descending (paper, Sec. III-C)."""
    keep = pooled < cfg.safe_distance
    d = pooled[keep].astype(np.float64)
    th = bearings[keep]
    order = np.lexsort((-th, -d))
    return np.stack([d[order], th[order]], axis=1).astype(np.float32).reshape(-1, 2)


def padded_obstacles(points: np.ndarray, cfg: PerceptionConfig) -> np.ndarray:
    """float32[36, 2]: the obstacle list front-padded with (d_s, 0) "no threat" entries, so the
    nearest obstacle is always last (the policy's fixed-size input)."""
    n = cfg.beams // cfg.pool
    out = np.zeros((n, 2), dtype=np.float32)
    out[:, 0] = cfg.safe_distance
    k = min(len(points), n)
    if k:
        out[n - k :] = points[len(points) - k :]
    return out


def congestion(ranges: np.ndarray, cfg: PerceptionConfig) -> float:
    """C^t = (1/n) sum_i 1 / log_{d_s}(l_i + 1) over the n beams (paper eq. 7).

    Beams with no return (inf) or unknown (NaN) contribute 0 (nothing seen within range).
    """
    r = np.fmin(np.asarray(ranges, np.float64), np.inf)  # NaN -> inf, whose term is 0
    return float(math.log(cfg.safe_distance) * np.reciprocal(np.log(r + 1.0)).sum() / len(r))


def update_distance(c: float, cfg: PerceptionConfig) -> float:
    """d_u = clip(alpha C + beta, update_min, update_max) [m] (paper eq. 8)."""
    return float(
        np.clip(cfg.congestion_alpha * c + cfg.congestion_beta, cfg.update_min, cfg.update_max)
    )


@dataclass(frozen=True)
class PerceptionFront:
    """What perception derives from a scan before the maps: the controller's obstacle
    encoding and the update rule's congestion (cheap; the service publishes it first)."""

    ranges: np.ndarray  # float32[beams] policy-geometry ranges
    pooled: np.ndarray  # float32[36]
    points: np.ndarray  # float32[k, 2] threat-sorted obstacles within d_s
    congestion: float
    update_distance: float  # [m]
    invalid_fraction: float
    degraded: bool


@dataclass(frozen=True)
class PerceptionOutput(PerceptionFront):
    """Everything perception derives from one scan (robot frame): the front and the maps."""

    lomap: np.ndarray  # uint8[H, W]
    mask: np.ndarray  # bool[225]


class Perception:
    """The perception core the service and the in-process evaluation both call."""

    def __init__(self, cfg: PerceptionConfig) -> None:
        self.cfg = cfg
        self.polar = sector_polar(cfg)
        self.rays = RayTable(cfg)
        self.sectors = _sector_table(cfg)  # shared: every Perception of a config has the same

    def process_lidar(self, ranges: np.ndarray, robot: RobotProfile) -> PerceptionOutput:
        """:meth:`process` for a scan from ``robot``'s own lidar (its geometry from the profile)."""
        return self.process(
            ranges,
            robot.lidar_angle_min,
            robot.lidar_increment,
            robot.lidar_range_min,
            robot.lidar_range_max,
        )

    def process(
        self,
        ranges: np.ndarray,
        angle_min: float,
        angle_increment: float,
        range_min: float,
        range_max: float,
    ) -> PerceptionOutput:
        f = self.front(ranges, angle_min, angle_increment, range_min, range_max)
        lomap, mask = self.maps(f.ranges)
        front = {fld.name: getattr(f, fld.name) for fld in dataclasses.fields(f)}
        return PerceptionOutput(**front, lomap=lomap, mask=mask)

    def front(
        self,
        ranges: np.ndarray,
        angle_min: float,
        angle_increment: float,
        range_min: float,
        range_max: float,
    ) -> PerceptionFront:
        """The first half of :meth:`process`: scan adaptation, obstacle encoding, congestion."""
        cfg = self.cfg
        r, invalid = adapt_scan(ranges, angle_min, angle_increment, range_min, range_max, cfg)
        pooled, bearings = min_pool(r, cfg)
        c = congestion(r, cfg)
        return PerceptionFront(
            ranges=r,
            pooled=pooled,
            points=obstacle_list(pooled, bearings, cfg),
            congestion=c,
            update_distance=update_distance(c, cfg),
            invalid_fraction=invalid,
            degraded=invalid > cfg.max_invalid_fraction,
        )

    def maps(self, ranges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The second half: (LOMap uint8[H, W], sector mask bool[225]) of :meth:`front`'s
        ranges; the planner needs them only when it chooses a sub-goal."""
        return self.rays.lomap(ranges), self.sectors.mask(ranges)


def goal_in_sight(lomap: np.ndarray, d: float, theta: float, cfg: PerceptionConfig) -> bool:
    """Whether the robot-frame goal (d, theta) is within lidar range with a clear path on the
    LOMap: where the planner hands the last leg to the low level, and the training env ends
    an episode."""
    return d <= cfg.range_max and lomap_clear_path(lomap, d, theta, cfg)


def lomap_cells(x: Any, y: Any, n: int, res: float) -> tuple[np.ndarray, np.ndarray]:
    """Cell indices (i, j) of robot-frame points in an n x n LOMap of cell size ``res``
    (centred on the robot)."""
    half = n / 2.0
    return (
        np.floor(np.asarray(x) / res + half).astype(np.int64),
        np.floor(np.asarray(y) / res + half).astype(np.int64),
    )


def _line_cells(
    n: int, d: float, theta: float, cfg: PerceptionConfig
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The LOMap cells (i, j) of samples ``lomap_step`` cells apart along the straight line
    from the robot to the robot-frame point (d, theta), and which of them lie in the map."""
    steps = int(math.ceil(d / (cfg.lomap_resolution * cfg.lomap_step))) + 1
    t = d * np.arange(steps + 1) / steps
    i, j = lomap_cells(math.cos(theta) * t, math.sin(theta) * t, n, cfg.lomap_resolution)
    return i, j, (i >= 0) & (i < n) & (j >= 0) & (j < n)


def lomap_line_hits(lomap: np.ndarray, d: float, theta: float, cfg: PerceptionConfig) -> np.ndarray:
    """float[K, 2]: the robot-frame centres of the occupied LOMap cells that the straight line
    from the robot to the robot-frame point (d, theta) crosses where it runs in the map (no
    margin: unlike the last-leg test, a robot touching a wall beside the line is not blocked)."""
    n = lomap.shape[0]
    i, j, inside = _line_cells(n, d, theta, cfg)
    i, j = i[inside], j[inside]
    hit = lomap[i, j] == OCCUPIED
    return (np.stack([i[hit], j[hit]], axis=1) + 0.5 - n / 2.0) * cfg.lomap_resolution


def occupied_near(
    lomap: np.ndarray, x: np.ndarray, y: np.ndarray, cfg: PerceptionConfig, slack: int = 1
) -> bool:
    """Whether any of the points (x, y), in the robot frame ``lomap`` was taken in, lies within
    ``slack`` cells of one of its occupied cells."""
    n = lomap.shape[0]
    for a, b in zip(*lomap_cells(x, y, n, cfg.lomap_resolution), strict=True):
        cells = lomap[
            max(a - slack, 0) : max(a + slack + 1, 0), max(b - slack, 0) : max(b + slack + 1, 0)
        ]
        if (cells == OCCUPIED).any():
            return True
    return False


def lomap_clear_path(lomap: np.ndarray, d: float, theta: float, cfg: PerceptionConfig) -> bool:
    """Whether the straight line from the robot to the robot-frame point (d, theta) runs
    through observed-free LOMap cells with the robot radius to spare (the last-leg test):
    every sample along it (``lomap_step`` cells apart) in the map, on a free cell, with no
    occupied cell in the square of the robot radius around it."""
    n = lomap.shape[0]
    rad = int(math.ceil(cfg.robot_radius / cfg.lomap_resolution))
    i, j, inside = _line_cells(n, d, theta, cfg)
    if not inside.all():
        return False
    if (lomap[i, j] != FREE).any():
        return False
    # occupied cells in each sample's square (clipped to the map), from a summed-area table
    sat = np.zeros((n + 1, n + 1), np.int64)
    sat[1:, 1:] = (lomap == OCCUPIED).cumsum(axis=0).cumsum(axis=1)
    i0, i1 = np.maximum(i - rad, 0), np.minimum(i + rad + 1, n)
    j0, j1 = np.maximum(j - rad, 0), np.minimum(j + rad + 1, n)
    return not (sat[i1, j1] - sat[i0, j1] - sat[i1, j0] + sat[i0, j0]).any()
