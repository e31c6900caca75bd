"""A sub-goal chooser that plans on what the robot sees now: no map, no learning.

At a decision it takes the current LOMap (robot frame), blocks its occupied cells grown by
``inflate`` cells along rows and columns, and computes a geodesic distance to the goal over
the rest (8-connected, :func:`geodesic`): from the goal's cell when the goal lies on the map,
else from every open cell on the map's border, each starting at its straight-line distance to
the goal (optimistic beyond what the lidar reaches). Unknown cells cost ``unknown_cost`` times
a free one per metre, and
cells within ``trail_radius`` of the robot's positions at this goal's last ``trail``
decisions cost ``trail_cost`` more (the only memory: places it has been, as the learned
policy's trail plane has them). It chooses the allowed sector whose point has the smallest
distance. Everything it uses is in the learned policy's observation, so its choices are ones a
network could learn from that observation, unlike the map's A* oracle's.

It runs in numpy (its Dijkstra relaxed to the same distances, bit for bit, as the oracle's
compiled one), so the highlevel service that runs it, alone or as the learned policy's
tie-break (:class:`LocalTieBreak`, ``tie_margin``), loads no numba.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from zenav.config import ROOT, load
from zenav.perception.core import OCCUPIED, UNKNOWN, PerceptionConfig, sector_polar
from zenav.planning.highlevel import HighLevelObs, SubgoalPolicy, trail_points


@dataclass(frozen=True)
class LocalPlannerConfig:
    """inflate: occupied cells grow by this many cells (in steps along rows and columns)
    before planning (the robot's radius).
    unknown_cost: the cost of a metre through an unknown cell, in free metres (1: optimistic).
    trail: how many of the robot's positions at its last decisions count. trail_cost: extra
    cost per metre near one of them. trail_radius: how near [m]."""

    inflate: int = 1
    unknown_cost: float = 1.0
    trail: int = 16
    trail_cost: float = 2.0
    trail_radius: float = 0.75

    def validate(self) -> None:
        if self.inflate < 0 or self.trail < 0:
            raise ValueError("inflate and trail must be >= 0")
        if self.unknown_cost < 1.0 or self.trail_cost < 0 or self.trail_radius <= 0:
            raise ValueError("unknown_cost >= 1, trail_cost >= 0 and trail_radius > 0")


def load_local_planner_config(path: str = "config/local_planner.yaml") -> LocalPlannerConfig:
    return load(LocalPlannerConfig, ROOT / path)


#: the 8 moves of :func:`geodesic`, as (row, column) steps
MOVES = tuple((di, dj) for di in (-1, 0, 1) for dj in (-1, 0, 1) if (di, dj) != (0, 0))


def geodesic(free: np.ndarray, step: np.ndarray, seeds: np.ndarray, res: float) -> np.ndarray:
    """The oracle's :func:`zenav.planning.oracle.geodesic` in numpy, bit for bit: 8-connected
    distances over the ``free`` cells from the seeded ones, a move costing its length times
    the mean of its two cells' ``step``, never between two blocked cells' corners. Relaxed to
    its fixed point (each sweep takes every move at once), which for positive costs is the one
    Dijkstra's order reaches, with the same float operations on every move: tested against it.
    For the small LOMap (milliseconds), so that the services need not load numba."""
    H, W = free.shape
    dist = np.where(free & np.isfinite(seeds), seeds, np.inf)
    moves = []
    for di, dj in MOVES:
        vi, vj = slice(max(di, 0), H + min(di, 0)), slice(max(dj, 0), W + min(dj, 0))
        ui, uj = slice(max(-di, 0), H + min(-di, 0)), slice(max(-dj, 0), W + min(-dj, 0))
        ok = free[vi, vj] & free[ui, uj]
        diagonal = di != 0 and dj != 0
        if diagonal:  # no corner cutting: both cells beside the move are free
            ok &= free[vi, uj] & free[ui, vj]
        w = res * math.sqrt(2.0) if diagonal else res
        moves.append((vi, vj, ui, uj, ok, w * 0.5 * (step[ui, uj] + step[vi, vj])))
    while True:
        new = dist.copy()
        for vi, vj, ui, uj, ok, cost in moves:
            np.minimum(new[vi, vj], np.where(ok, dist[ui, uj] + cost, np.inf), out=new[vi, vj])
        if np.array_equal(new, dist):
            return dist
        dist = new


def local_field(
    lomap: np.ndarray,
    gx: float,
    gy: float,
    res: float,
    inflate: int,
    unknown_cost: float,
    trail: np.ndarray,
    trail_cost: float,
    trail_radius: float,
) -> np.ndarray:
    """float64[n, n]: the distance [m] from each cell of ``lomap`` (uint8[n, n], robot frame,
    axis 0 x, axis 1 y, the robot at the centre) to the goal (gx, gy) [m, robot frame];
    ``inf`` for blocked and unreachable cells. ``trail``: float[k, 2] positions [m, robot
    frame] whose neighbourhood costs more."""
    n = lomap.shape[0]
    occupied = lomap == OCCUPIED
    blocked = occupied.copy()
    for a in range(-inflate, inflate + 1):  # a diamond: cells, not corners
        for b in range(abs(a) - inflate, inflate - abs(a) + 1):
            src = occupied[max(-a, 0) : n - max(a, 0), max(-b, 0) : n - max(b, 0)]
            blocked[max(a, 0) : n - max(-a, 0), max(b, 0) : n - max(-b, 0)] |= src
    c = (np.arange(n) + 0.5 - n / 2) * res  # cell centres [m]
    x, y = c[:, None], c[None, :]
    step = np.where(lomap == UNKNOWN, unknown_cost, 1.0)
    r2 = trail_radius * trail_radius
    for tx, ty in np.asarray(trail, np.float64).reshape(-1, 2):
        step = np.where((x - tx) ** 2 + (y - ty) ** 2 < r2, step + trail_cost, step)
    seeds = np.full((n, n), np.inf)
    gi = int(math.floor(gx / res + n / 2))
    gj = int(math.floor(gy / res + n / 2))
    if 0 <= gi < n and 0 <= gj < n:
        seeds[gi, gj] = 0.0
    else:  # beyond the map: through its border, at the straight line's length from there
        border = np.zeros((n, n), bool)
        border[[0, -1], :] = border[:, [0, -1]] = True
        seeds[border] = np.sqrt((x - gx) ** 2 + (y - gy) ** 2)[border]
    return geodesic(~blocked, step, seeds, res)


def local_distances(
    lomap: np.ndarray,
    goal_polar: tuple[float, float],
    sectors: np.ndarray,
    polar: np.ndarray,
    trail: np.ndarray,
    res: float,
    cfg: LocalPlannerConfig,
) -> np.ndarray:
    """float64[len(sectors)]: the :func:`local_field` distance to the goal from the point of
    each of ``sectors`` (indices into ``polar``: d, theta); ``inf`` for points off the map,
    blocked or cut off."""
    d, th = goal_polar
    field = local_field(
        lomap,
        d * math.cos(th),
        d * math.sin(th),
        res,
        cfg.inflate,
        cfg.unknown_cost,
        np.asarray(trail, np.float64).reshape(-1, 2),
        cfg.trail_cost,
        cfg.trail_radius,
    )
    n = lomap.shape[0]
    sd, sth = polar[sectors, 0], polar[sectors, 1]
    i = np.floor(sd * np.cos(sth) / res + n / 2).astype(np.int64)
    j = np.floor(sd * np.sin(sth) / res + n / 2).astype(np.int64)
    inside = (i >= 0) & (i < n) & (j >= 0) & (j < n)
    vals = np.full(len(sectors), np.inf)
    vals[inside] = field[i[inside], j[inside]]
    return vals


def local_nearest(
    lomap: np.ndarray,
    goal_polar: tuple[float, float],
    sectors: np.ndarray,
    polar: np.ndarray,
    trail: np.ndarray,
    res: float,
    cfg: LocalPlannerConfig,
) -> int:
    """Of ``sectors`` (indices into ``polar``: d, theta), the one whose point
    :func:`local_field` puts nearest the goal; -1 when there is none or none reaches it."""
    if len(sectors) == 0:
        return -1
    vals = local_distances(lomap, goal_polar, sectors, polar, trail, res, cfg)
    if not np.isfinite(vals).any():
        return -1
    return int(sectors[int(np.argmin(vals))])


def local_sector(
    lomap: np.ndarray,
    goal_polar: tuple[float, float],
    mask: np.ndarray,
    polar: np.ndarray,
    trail: np.ndarray,
    res: float,
    cfg: LocalPlannerConfig,
) -> int:
    """The allowed sector (``mask``) whose point (``polar``: d, theta) is nearest the goal by
    :func:`local_field`; -1 when none is allowed or none reaches it."""
    allowed = np.flatnonzero(np.asarray(mask, bool))
    return local_nearest(lomap, goal_polar, allowed, polar, trail, res, cfg)


def nearest_in_view(
    obs: HighLevelObs, sectors: np.ndarray, polar: np.ndarray, res: float, cfg: LocalPlannerConfig
) -> int:
    """:func:`local_nearest` from a decision's observation: its newest LOMap, its goal and its
    trail (the positions at this goal's last ``cfg.trail`` decisions)."""
    trail = trail_points(obs.pose, obs.visited, cfg.trail)
    return local_nearest(obs.lomaps[0], obs.goal_polar, sectors, polar, trail, res, cfg)


class LocalTieBreak:
    """For the learned policy (``tie_margin`` in config/highlevel.yaml): among the allowed
    sectors whose Q is within ``margin`` of the best, the one :func:`local_field` puts
    nearest the goal; the best Q's sector when none of them reaches it. The network's values
    decide where they differ by more (its learned way out of a trap), the map it sees where
    they barely do (a detour the values do not tell from the direct way)."""

    def __init__(self, pcfg: PerceptionConfig, cfg: LocalPlannerConfig, margin: float) -> None:
        if margin <= 0:
            raise ValueError(f"tie margin must be positive, not {margin}")
        self.pcfg, self.cfg, self.margin = pcfg, cfg, margin
        self.polar = sector_polar(pcfg)

    def __call__(self, obs: HighLevelObs, q: np.ndarray) -> int:
        """``q``: float[S], masked sectors already at the mask's value (below every allowed
        one); returns a sector index."""
        best = int(np.argmax(q))
        mask = np.asarray(obs.mask, bool)
        near = np.flatnonzero(mask & (q >= q[best] - self.margin))
        if len(near) < 2:
            return best
        k = nearest_in_view(obs, near, self.polar, self.pcfg.lomap_resolution, self.cfg)
        return best if k < 0 else k


class LocalPlannerPolicy:
    """:func:`local_sector` as a sub-goal policy (``policy: local`` in config/highlevel.yaml):
    mapless, so the highlevel service runs it like the learned one."""

    def __init__(
        self, pcfg: PerceptionConfig, cfg: LocalPlannerConfig, fallback: SubgoalPolicy
    ) -> None:
        self.pcfg = pcfg
        self.cfg = cfg
        self.polar = sector_polar(pcfg)
        self.fallback = fallback

    def choose(self, obs: HighLevelObs) -> tuple[float, float, int]:
        allowed = np.flatnonzero(np.asarray(obs.mask, bool))
        k = nearest_in_view(obs, allowed, self.polar, self.pcfg.lomap_resolution, self.cfg)
        if k < 0:
            return self.fallback.choose(obs)
        return float(self.polar[k, 0]), float(self.polar[k, 1]), k
