"""Safety filter core: speed suppression before the wheels.

Pipeline for each command (all geometry in the odom frame, SI units):

1. ``track``: the scan's returns are split into clusters (consecutive beams whose ranges jump
   less than ``cluster_gap``); small clusters (narrower than ``max_object_width``) are candidate
   moving objects, associated with existing tracks by a gated optimal assignment
   (``lap.lapjv``: as many pairs within the gate as possible, the nearest of them), their velocity
   smoothed (alpha-beta filter). Nothing from the simulator's truth is used.
2. ``forward simulation``: the command is scaled by s in [0, 1] and rolled out over
   ``horizon_s``; contact is predicted against every static return (searched in a k-d tree and
   marked cells, built once per scan when first needed: :class:`StaticReturns`) and against the
   tracks moving faster than ``moving_speed`` at their predicted positions. ttc(s) is the time of
   the first predicted contact (inf if none within the horizon).
3. ``zones`` (one config block each, Nav2 collision monitor style): stop (ttc(1) < stop time ->
   factor 0), slowdown (ttc(1) < slowdown time -> factor <= slowdown factor), approach (the
   largest s with ttc(s) >= approach time). The most restrictive wins, by the explicit order
   ``ZONE_ORDER`` (lowest factor; ties by order).
4. ``no sitting duck``: when suppression would not delay the predicted contact (a pedestrian
   heading into the robot hits it stopped too), the scale that delays it most is taken.
5. ``never trap``: a command whose rollout never comes closer to anything than the robot is now
   passes unchanged; when stopped, the rotation is kept (a circular footprint's clearance does
   not change when it turns in place).
6. ``stale``: a scan or odometry older than ``max_age_s`` relative to the command stops the
   robot with the reason.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import lap
import numpy as np

from zenav.config import ROOT, load

if TYPE_CHECKING:
    from scipy.spatial import cKDTree

#: Association cost of a track-cluster pair beyond the gate: more than any sum of pairs within
#: it [m], so the assignment first matches as many gated pairs as it can.
GATED_COST = 1e6

#: Zone kinds from most to least restrictive (ties in factor are broken by this order).
ZONE_ORDER = ("stop", "slowdown", "approach")


@dataclass(frozen=True)
class Zone:
    """One zone. kind: stop | slowdown | approach. time_s: ttc threshold [s]. factor: the
    slowdown zone's speed factor (unused by the others)."""

    kind: str
    time_s: float
    factor: float = 0.0

    def validate(self) -> None:
        if self.kind not in ZONE_ORDER:
            raise ValueError(f"zone kind must be one of {list(ZONE_ORDER)}")
        if self.time_s <= 0 or not 0 <= self.factor <= 1:
            raise ValueError("zone time_s must be > 0 and factor in [0, 1]")


@dataclass(frozen=True)
class SafetyConfig:
    """radius: footprint [m]. static_margin, moving_margin: extra clearance to static returns
    and to tracked objects [m]. pedestrian_radius: assumed radius of a tracked object [m].
    horizon_s, dt_s: rollout [s]. scales: the approach zone's speed scale is found to 2^-scales
    (two batched grids); the no-sitting-duck search tries scales + 1 evenly spaced scales.
    cluster_gap [m], max_object_width [m], min_cluster_points: clustering. gate [m]: association
    distance per second of prediction (plus gate_min [m]). alpha, beta: tracker gains.
    moving_speed [m/s]: slower tracks count as static. track_timeout_s: a track not seen for
    this long is dropped. max_age_s: stale inputs [s]. trap_epsilon [m]: a rollout that never
    gets closer than the current clearance minus this passes. tree_pairs: nearest-return
    queries with more (sample, return) pairs use the static returns' k-d tree, smaller ones
    brute force (speed only, exact either way: :class:`StaticReturns`). zones: see ``Zone``."""

    radius: float = 0.2
    static_margin: float = 0.05
    moving_margin: float = 0.15
    pedestrian_radius: float = 0.25
    horizon_s: float = 2.0
    dt_s: float = 0.1
    scales: int = 8
    cluster_gap: float = 0.3
    max_object_width: float = 1.0
    min_cluster_points: int = 2
    gate: float = 2.0
    gate_min: float = 0.5
    alpha: float = 0.5
    beta: float = 0.3
    moving_speed: float = 0.2
    track_timeout_s: float = 0.5
    max_age_s: float = 0.35
    trap_epsilon: float = 0.005
    tree_pairs: int = 20000
    zones: list[Zone] = field(
        default_factory=lambda: [
            Zone("stop", 0.4),
            Zone("slowdown", 1.0, 0.5),
            Zone("approach", 1.5),
        ]
    )


def load_safety_config(path: str = "config/safety.yaml") -> SafetyConfig:
    return load(SafetyConfig, ROOT / path)


@dataclass(frozen=True)
class Verdict:
    """The filter's decision: the command to send, the factor applied, the zone kind (or
    "stale" / "" when untouched), ttc at full command [s] (inf if none), reason."""

    v: float
    w: float
    factor: float
    kind: str
    ttc: float
    reason: str

    @property
    def intervened(self) -> bool:
        return self.kind != ""


class _Index:
    """The search structures of one scan's static returns, each built on the first query that
    needs it (most commands need neither; a command among walls and furniture needs both, then
    reuses them for every rollout until the next scan): the k-d tree of the returns, and the
    square cells of side ``cell`` around them, a cell marked when it or one of its 8 neighbours
    holds a return. A sample in an unmarked cell has no return within ``cell`` of it (a nearer
    one would lie in a neighbouring cell), so searches bounded by ``cell`` skip it."""

    def __init__(self, points: np.ndarray, cell: float) -> None:
        self.points = points
        self.cell = cell
        self.origin = points.min(axis=0) - cell  # every return's cell index >= 1

    @functools.cached_property
    def tree(self) -> cKDTree:
        from scipy.spatial import cKDTree  # here: the tracker alone (the low level's) needs none

        return cKDTree(self.points)

    @functools.cached_property
    def marked(self) -> np.ndarray:
        ij = np.floor((self.points - self.origin) / self.cell).astype(np.int64)
        occ = np.zeros(tuple(ij.max(axis=0) + 2), dtype=np.bool_)
        occ[ij[:, 0], ij[:, 1]] = True
        near = occ.copy()  # grown by one cell in each axis: the 3 x 3 neighbourhood
        near[1:] |= occ[:-1]
        near[:-1] |= occ[1:]
        grown = near.copy()
        grown[:, 1:] |= near[:, :-1]
        grown[:, :-1] |= near[:, 1:]
        return grown

    def candidates(self, q: np.ndarray) -> np.ndarray:
        """bool[k]: the samples ``q`` float[k, 2] that may have a return within ``cell``."""
        marked = self.marked
        ij = np.floor((q - self.origin) / self.cell).astype(np.int64)
        inside = ((ij >= 0) & (ij < marked.shape)).all(axis=1)
        out = np.zeros(len(q), dtype=np.bool_)
        out[inside] = marked[ij[inside, 0], ij[inside, 1]]
        return out


class StaticReturns:
    """Static returns float[n, 2] (odom frame) and their distance to rollout samples.

    Made with the scan (:meth:`SafetyFilter.observe`), with a k-d tree (``scipy.spatial.cKDTree``)
    and the cells of side ``cell`` near a return (:class:`_Index`, built when first needed, once per
    scan): among walls and furniture the approach zone's grids roll out some 320 samples against
    several hundred returns; the cells rule out most samples at once, and the tree answers each of
    the rest with one bounded nearest-neighbour search instead of a test against every return near
    it. Batches of at most ``tree_pairs`` (sample, return) pairs (a command's first rollout) are
    cheaper by brute force. Exact either way."""

    __slots__ = ("_index", "points", "tree_pairs")

    def __init__(
        self,
        points: np.ndarray,
        tree_pairs: int = 0,
        cell: float = 0.0,
        index: _Index | None = None,
    ) -> None:
        self.points = np.asarray(points, np.float64).reshape(-1, 2)
        self.tree_pairs = tree_pairs
        if index is None and len(self.points):
            index = _Index(self.points, cell)
        self._index = index

    def __len__(self) -> int:
        return len(self.points)

    def squared_distances(self, x: float, y: float) -> np.ndarray:
        """Squared distance [m^2] of each return to (x, y), float[n]."""
        return (self.points[:, 0] - x) ** 2 + (self.points[:, 1] - y) ** 2

    def subset(self, keep: np.ndarray) -> StaticReturns:
        """The returns where ``keep`` bool[n] is set, for brute force, sharing this index: the
        two answer :meth:`nearest` alike wherever the returns left out lie beyond ``bound``."""
        return StaticReturns(self.points[keep], self.tree_pairs, index=self._index)

    def nearest(self, xs: np.ndarray, ys: np.ndarray, bound: float = math.inf) -> np.ndarray:
        """Distance [m] from each point (``xs``, ``ys``), float arrays of one shape, to its
        nearest return, exact where it is below ``bound``; elsewhere some value >= bound (inf
        when no return lies within it, or there are none)."""
        index = self._index
        if index is None or not len(self.points):
            return np.full(np.shape(xs), math.inf)
        if np.size(xs) * len(self.points) <= self.tree_pairs:
            dx = self.points[:, 0] - xs[..., None]
            dy = self.points[:, 1] - ys[..., None]
            return np.sqrt((dx * dx + dy * dy).min(axis=-1))
        q = np.stack([np.ravel(xs), np.ravel(ys)], axis=1)
        if not 0 < bound <= index.cell:
            d, _ = index.tree.query(q, distance_upper_bound=bound)
            return np.asarray(d, np.float64).reshape(np.shape(xs))
        out = np.full(len(q), math.inf)
        ask = index.candidates(q)
        if ask.any():
            out[ask] = index.tree.query(q[ask], distance_upper_bound=bound)[0]
        return out.reshape(np.shape(xs))


def as_static(
    static: np.ndarray | StaticReturns, tree_pairs: int = 0, cell: float = 0.0
) -> StaticReturns:
    """``static`` as :class:`StaticReturns` (an array of returns float[n, 2] gets its index)."""
    if isinstance(static, StaticReturns):
        return static
    return StaticReturns(static, tree_pairs, cell)


def _rollout_ttc(
    x0: float,
    y0: float,
    th0: float,
    v: float,
    w: float,
    scales: np.ndarray,
    steps: int,
    dt: float,
    static: StaticReturns,
    r_static: float,
    movers: np.ndarray,
    r_moving: float,
    clear0: float,
    eps: float,
) -> tuple[np.ndarray, np.ndarray]:
    """For each scale s, the rollout of (s v, s w): (time of first contact or inf, whether it
    ever gets closer than clear0 - eps), float[m] and bool[m].

    A return farther than the contact radius plus clear0 - eps from a sample can neither be
    touched there nor come closer than clear0 - eps, so the static query is bounded by that."""
    sc = np.asarray(scales, np.float64).reshape(-1, 1)
    k = np.arange(steps)
    th = th0 + (sc * w) * dt * k  # heading before each step [m, steps]
    step = sc * v * dt
    xs = x0 + np.cumsum(step * np.cos(th), axis=1)
    ys = y0 + np.cumsum(step * np.sin(th), axis=1)
    tol = r_static + (max(0.0, clear0 - eps) if math.isfinite(clear0) else 0.0)
    best = static.nearest(xs, ys, tol) - r_static  # inf beyond tol
    if len(movers):
        t = dt * (k + 1)[:, None]
        dx = movers[:, 0] + movers[:, 2] * t - xs[..., None]
        dy = movers[:, 1] + movers[:, 3] * t - ys[..., None]
        best = np.minimum(best, np.sqrt((dx * dx + dy * dy).min(axis=-1)) - r_moving)
    contact = best < 0.0
    first = contact.argmax(axis=1)
    hit = contact[np.arange(len(first)), first]
    ttc = np.where(hit, dt * (first + 1), math.inf)
    # a rollout that touches counts as closer; one that does not, if any step comes closer
    closer = hit | (best < clear0 - eps).any(axis=1)
    return ttc, closer


def _clusters(
    r: np.ndarray, gap: float, min_pts: int, max_width: float, xs: np.ndarray, ys: np.ndarray
) -> np.ndarray:
    """Centroids float[k, 2] (odom frame) of small clusters of consecutive finite returns:
    runs of beams whose ranges jump less than ``gap`` from one to the next, at least
    ``min_pts`` long and no wider than ``max_width`` end to end."""
    ok = np.isfinite(r)
    if not ok.any():
        return np.zeros((0, 2))
    with np.errstate(invalid="ignore"):
        joined = ok[1:] & ok[:-1] & (np.abs(np.diff(r)) < gap)
    start = ok & ~np.concatenate([[False], joined])
    label = np.cumsum(start) - 1  # run index of each finite beam
    idx = np.flatnonzero(ok)
    lab = label[idx]
    runs = int(start.sum())
    cnt = np.bincount(lab, minlength=runs)
    first = np.flatnonzero(start)
    last = first + cnt - 1
    width = np.hypot(xs[last] - xs[first], ys[last] - ys[first])
    keep = (cnt >= min_pts) & (width <= max_width)
    cx = np.bincount(lab, weights=xs[idx], minlength=runs) / cnt
    cy = np.bincount(lab, weights=ys[idx], minlength=runs) / cnt
    return np.stack([cx[keep], cy[keep]], axis=1)


def odom_points(
    ranges: np.ndarray, angles: np.ndarray, pose: tuple[float, float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """A robot-frame scan (ranges, bearings) at the odom ``pose`` -> (its returns in the odom
    frame float[n, 2], in beam order, and whether each beam has one, bool[n]). A beam without a
    return (no return in range, unknown) gets the robot's position (the cluster pass skips it)."""
    r = np.asarray(ranges, np.float64)
    a = np.asarray(angles, np.float64) + pose[2]
    ok = np.isfinite(r)
    rf = np.where(ok, r, 0.0)
    return np.stack([pose[0] + rf * np.cos(a), pose[1] + rf * np.sin(a)], axis=1), ok


class Tracker:
    """Moving-object tracks from scan clusters (odom frame): state (x, y, vx, vy); ``origin``
    float[m, 2] is where each track was first seen."""

    def __init__(self, cfg: SafetyConfig) -> None:
        self.cfg = cfg
        self.reset()

    def reset(self) -> None:
        self.tracks = np.zeros((0, 4))
        self.seen = np.zeros(0)
        self.origin = np.zeros((0, 2))
        self.stamp: float | None = None

    def update(self, points: np.ndarray, ranges: np.ndarray, stamp: float) -> np.ndarray:
        """Update with the returns (odom-frame points float[n, 2] in beam order, ranges float[n])
        at ``stamp``; return the tracks float[m, 4]."""
        cfg = self.cfg
        cents = _clusters(
            np.asarray(ranges, np.float64),
            cfg.cluster_gap,
            cfg.min_cluster_points,
            cfg.max_object_width,
            points[:, 0].copy(),
            points[:, 1].copy(),
        )
        dt = 0.0 if self.stamp is None else max(0.0, stamp - self.stamp)
        self.stamp = stamp
        pred = self.tracks[:, :2] + self.tracks[:, 2:] * dt
        used = np.zeros(len(cents), bool)
        keep = np.zeros(len(self.tracks), bool)
        gate = cfg.gate_min + cfg.gate * dt
        if len(self.tracks) and len(cents):
            diff = pred[:, None, :] - cents[None, :, :]
            d = np.sqrt((diff * diff).sum(axis=-1))
            # the most pairs within the gate, and of those the nearest (pairs beyond the gate
            # cost more than any set of pairs within it, and are dropped after)
            _, col_of, _ = lap.lapjv(np.where(d > gate, GATED_COST, d), extend_cost=True)
            ti = np.flatnonzero(col_of >= 0)
            ti = ti[d[ti, col_of[ti]] <= gate]
            ci = col_of[ti]
            used[ci] = True
            keep[ti] = True
            resid = cents[ci] - pred[ti]
            self.tracks[ti, :2] = pred[ti] + cfg.alpha * resid
            if dt > 0:
                self.tracks[ti, 2:] += cfg.beta * resid / dt
            self.seen[ti] = stamp
        stale = (~keep) & (stamp - self.seen > cfg.track_timeout_s)
        if len(self.tracks):
            self.tracks[~keep, :2] = pred[~keep]
        self.tracks = self.tracks[~stale]
        self.seen = self.seen[~stale]
        self.origin = self.origin[~stale]
        new = cents[~used]
        if len(new):
            self.tracks = np.vstack([self.tracks, np.hstack([new, np.zeros((len(new), 2))])])
            self.seen = np.concatenate([self.seen, np.full(len(new), stamp)])
            self.origin = np.vstack([self.origin, new])
        return self.tracks


class SafetyFilter:
    """The filter core the service and in-process evaluation both call."""

    def __init__(self, cfg: SafetyConfig) -> None:
        self.cfg = cfg
        self.tracker = Tracker(cfg)
        self.interventions = 0
        self._zones = sorted(cfg.zones, key=lambda z: ZONE_ORDER.index(z.kind))
        self._steps = max(1, round(cfg.horizon_s / cfg.dt_s))  # rollout steps

    def reset(self) -> None:
        self.tracker.reset()
        self.interventions = 0

    def _static(self, static: np.ndarray | StaticReturns) -> StaticReturns:
        """Static returns with their index, its cells as wide as the contact radius (the bound
        of every rollout that only asks whether it touches)."""
        return as_static(static, self.cfg.tree_pairs, self.cfg.radius + self.cfg.static_margin)

    def observe(
        self, ranges: np.ndarray, angles: np.ndarray, pose: tuple[float, float, float], stamp: float
    ) -> tuple[StaticReturns, np.ndarray]:
        """Take one scan (robot-frame ranges/bearings) at the odom ``pose``: update the tracks;
        return (the static returns, with their search structures, and the moving tracks
        float[m, 4]) in the odom frame."""
        r = np.asarray(ranges, np.float64)
        pts, ok = odom_points(r, angles, pose)
        tracks = self.tracker.update(pts, r, stamp)
        moving = tracks[np.hypot(tracks[:, 2], tracks[:, 3]) >= self.cfg.moving_speed]
        static = pts[ok]
        if len(moving) and len(static):
            # returns on a moving object are its, not static: they are predicted with the track
            dx = static[:, None, 0] - moving[None, :, 0]
            dy = static[:, None, 1] - moving[None, :, 1]
            keep = self.cfg.pedestrian_radius + self.cfg.cluster_gap
            static = static[(dx * dx + dy * dy).min(axis=1) > keep * keep]
        return self._static(static), moving

    def ttc(
        self,
        pose: tuple[float, float, float],
        v: float,
        w: float,
        static: np.ndarray | StaticReturns,
        moving: np.ndarray,
        clear0: float = np.inf,
    ) -> tuple[float, bool]:
        """(time to contact [s] or inf, whether it comes closer than ``clear0``) of (v, w)."""
        ttc, closer = self.ttcs(pose, v, w, np.ones(1), static, moving, clear0)
        return float(ttc[0]), bool(closer[0])

    def ttcs(
        self,
        pose: tuple[float, float, float],
        v: float,
        w: float,
        scales: np.ndarray,
        static: np.ndarray | StaticReturns,
        moving: np.ndarray,
        clear0: float = np.inf,
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`ttc` of (s v, s w) for each of ``scales``, in one batch."""
        cfg = self.cfg
        return _rollout_ttc(
            pose[0],
            pose[1],
            pose[2],
            v,
            w,
            scales,
            self._steps,
            cfg.dt_s,
            self._static(static),
            cfg.radius + cfg.static_margin,
            moving.reshape(-1, 4),
            cfg.radius + cfg.pedestrian_radius + cfg.moving_margin,
            clear0,
            cfg.trap_epsilon,
        )

    def clearance(
        self,
        pose: tuple[float, float, float],
        static: np.ndarray | StaticReturns,
        moving: np.ndarray,
    ) -> float:
        """Current distance to contact [m] (the smallest of static and moving margins)."""
        cfg = self.cfg
        near = self._static(static).nearest(np.array(pose[0]), np.array(pose[1]))
        c = float(near) - cfg.radius - cfg.static_margin
        return min(c, self._moving_clearance(pose, moving))

    def _moving_clearance(self, pose: tuple[float, float, float], moving: np.ndarray) -> float:
        """Distance to contact with the nearest tracked moving object [m] (inf if none)."""
        if not len(moving):
            return math.inf
        d = float(np.min(np.hypot(moving[:, 0] - pose[0], moving[:, 1] - pose[1])))
        return d - self.cfg.radius - self.cfg.pedestrian_radius - self.cfg.moving_margin

    def filter(
        self,
        v: float,
        w: float,
        pose: tuple[float, float, float],
        static: np.ndarray | StaticReturns,
        moving: np.ndarray,
    ) -> Verdict:
        """Scale the command (v, w) so no contact is predicted (see the module docstring)."""
        cfg = self.cfg
        r_static = cfg.radius + cfg.static_margin
        moving_clear = self._moving_clearance(pose, moving)
        # every rollout below is of (v, w) scaled by at most 1: returns beyond its reach (plus
        # the current clearance, for the first) cannot matter to any; the nearest serves the
        # clearance and whether resting here is free
        full = self._static(static)
        d2 = full.squared_distances(pose[0], pose[1])
        static_clear = (math.sqrt(float(d2.min())) if len(d2) else math.inf) - r_static
        clear0 = min(static_clear, moving_clear)
        reach = abs(v) * self._steps * cfg.dt_s + r_static + max(0.0, clear0)
        static = full.subset(d2 < reach * reach)
        ttc1, closer = self.ttc(pose, v, w, static, moving, clear0)
        if not closer:  # never trap the robot: moving away from everything is always allowed
            return Verdict(v, w, 1.0, "", ttc1, "")
        rollouts = _Rollouts(self, pose, v, w, static, moving, ttc1)
        best = (1.0, "", "")
        for z in self._zones:
            if z.kind == "stop" and ttc1 < z.time_s:
                f = 0.0
            elif z.kind == "slowdown" and ttc1 < z.time_s:
                f = z.factor
            elif z.kind == "approach":
                f = self._approach_scale(rollouts, z.time_s)
            else:
                continue
            if f < best[0]:
                best = (f, z.kind, f"{z.kind}: contact predicted in {ttc1:.2f} s")
        f, kind, reason = best
        if not kind:
            return Verdict(v, w, 1.0, "", ttc1, "")
        # at rest every rollout sample is the pose itself: free iff no static return touches it
        resting_free = static_clear >= 0.0
        if f < 1.0 and resting_free and rollouts.ttcs([f])[0] < ttc1 + 0.5 * cfg.dt_s:
            # suppression would not delay the contact (something is heading into the robot):
            # take the scale that delays it most, preferring the faster on ties
            grid = np.linspace(1.0, 0.0, cfg.scales + 1)
            f = float(grid[int(np.argmax(rollouts.ttcs(grid)))])
            if f == 1.0:
                return Verdict(v, w, 1.0, "", ttc1, "")
            reason += f"; scale {f:.2f} delays it most"
        self.interventions += 1
        # when stopped, keep the rotation: turning in place does not change a circle's clearance
        return Verdict(f * v, w if f == 0.0 else f * w, f, kind, ttc1, reason)

    def _approach_scale(self, rollouts: _Rollouts, t_min: float) -> float:
        """The largest s in [0, 1] with ttc(s) >= t_min, to 2^-scales: the best of a coarse
        grid, then of a fine grid between it and the next coarse point (two batched passes
        instead of ``scales`` bisection steps, each a rollout)."""
        if rollouts.ttcs([1.0])[0] >= t_min:
            return 1.0
        coarse = 2 ** ((self.cfg.scales + 1) // 2)
        fine = 2**self.cfg.scales // coarse
        lo = rollouts.largest_ok(t_min, np.arange(coarse) / coarse, 0.0)
        return rollouts.largest_ok(t_min, lo + np.arange(1, fine) / (coarse * fine), lo)

    def stale(self, cmd_stamp: float, scan_stamp: float | None, odom_stamp: float | None) -> str:
        """The stale-input reason ("" when fresh)."""
        for name, st in (("scan", scan_stamp), ("odom", odom_stamp)):
            if st is None:
                return f"no {name} yet"
            if cmd_stamp - st > self.cfg.max_age_s:
                return f"{name} is {cmd_stamp - st:.2f} s old (limit {self.cfg.max_age_s} s)"
        return ""

    def step(
        self,
        v: float,
        w: float,
        cmd_stamp: float,
        ranges: np.ndarray | None,
        angles: np.ndarray,
        pose: tuple[float, float, float] | None,
        scan_stamp: float | None,
        odom_stamp: float | None,
    ) -> Verdict:
        """One command through the whole filter: staleness, tracking, zones. Time running
        backwards (a new episode, a replay) starts afresh: no tracks, no interventions."""
        self._restart_before(cmd_stamp)
        observed = None
        fresh = not self.stale(cmd_stamp, scan_stamp, odom_stamp)
        if fresh and ranges is not None and pose is not None and scan_stamp is not None:
            observed = self.observe(ranges, angles, pose, scan_stamp)
        return self.decide(v, w, cmd_stamp, pose, observed, scan_stamp, odom_stamp)

    def _restart_before(self, stamp: float) -> None:
        """Time running backwards (a new episode, a replay): no tracks, no interventions."""
        last = self.tracker.stamp
        if last is not None and stamp < last:
            self.reset()

    def prepare(
        self, ranges: np.ndarray, angles: np.ndarray, pose: tuple[float, float, float], stamp: float
    ) -> tuple[StaticReturns, np.ndarray]:
        """The scan's half of :meth:`step`, done as soon as scan and odometry are in (before
        the command): :meth:`observe`, starting afresh when time runs backwards. The static
        returns' search structures are left to the first command that needs them: built here,
        on every scan, they measured alike through this 2-core machine's graph
        (docs/benchmarks.md), and built on need they cost nothing for the many commands that
        need no search."""
        self._restart_before(stamp)
        return self.observe(ranges, angles, pose, stamp)

    def decide(
        self,
        v: float,
        w: float,
        cmd_stamp: float,
        pose: tuple[float, float, float] | None,
        observed: tuple[np.ndarray | StaticReturns, np.ndarray] | None,
        scan_stamp: float | None,
        odom_stamp: float | None,
    ) -> Verdict:
        """The command's half: staleness (or nothing observed yet: stop), then zones against
        what :meth:`prepare` returned. ``prepare`` then ``decide`` gives :meth:`step`'s
        verdict whenever the inputs are fresh."""
        why = self.stale(cmd_stamp, scan_stamp, odom_stamp)
        if why or observed is None or pose is None:
            self.interventions += 1
            return Verdict(0.0, 0.0, 0.0, "stale", -1.0, why or "missing input")
        return self.filter(v, w, pose, *observed)


class _Rollouts:
    """One command's rollouts by speed scale, each rolled out once: the zones, the approach
    search's two grids and the no-sitting-duck check ask for overlapping scales (0, 1/2, k/8
    are all on the coarse grid)."""

    def __init__(
        self,
        flt: SafetyFilter,
        pose: tuple[float, float, float],
        v: float,
        w: float,
        static: StaticReturns,
        moving: np.ndarray,
        ttc1: float,
    ) -> None:
        self._args = (flt, pose, v, w, static, moving)
        self._known: dict[float, float] = {1.0: ttc1}

    def ttcs(self, scales: np.ndarray | list[float]) -> np.ndarray:
        """Time to contact [s] (inf if none) of each of ``scales``."""
        want = [float(s) for s in scales]
        new = list(dict.fromkeys(s for s in want if s not in self._known))
        if new:
            flt, pose, v, w, static, moving = self._args
            got = flt.ttcs(pose, v, w, np.array(new), static, moving)[0]
            self._known.update(zip(new, got.tolist(), strict=True))
        return np.array([self._known[s] for s in want])

    def largest_ok(self, t_min: float, grid: np.ndarray, default: float) -> float:
        """The largest of ``grid``'s scales with ttc >= t_min (``default`` if none)."""
        ok = self.ttcs(grid) >= t_min
        return float(grid[np.flatnonzero(ok)[-1]]) if ok.any() else default
