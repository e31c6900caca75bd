"""Safety filter core: speed suppression before the wheels.

Pipeline for each command (all geometry in the odom frame, SI units):

1. ``track``: the scan's returns are split into clusters (consecutive beams whose ranges jump
   less than ``cluster_gap``); small clusters (narrower than ``max_object_width``) are candidate
   moving objects, associated with existing tracks by a gated optimal assignment
   (``lap.lapjv``: as many pairs within the gate as possible, the nearest of them), their velocity
   smoothed (alpha-beta filter). Nothing from the simulator's truth is used.
2. ``forward simulation``: the command is scaled by s in [0, 1] and rolled out over
   ``horizon_s``; contact is predicted against every static return and against the tracks
   moving faster than ``moving_speed`` at their predicted positions. ttc(s) is the time of the
   first predicted contact (inf if none within the horizon).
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

import math
from dataclasses import dataclass, field

import lap
import numpy as np

from zenav.config import ROOT, load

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
    gets closer than the current clearance minus this passes. zones: see ``Zone``.
    prune_pairs: a batch of rollouts with more (sample, return) pairs than this first leaves
    out the returns outside the cells around its samples (exact either way: it only decides
    which way is faster; one rollout against a few hundred returns is cheaper without)."""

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
    prune_pairs: int = 20000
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


def _near_samples(
    pts: np.ndarray, qx: np.ndarray, qy: np.ndarray, x0: float, y0: float, d: float
) -> np.ndarray:
    """The points of ``pts`` float[n, 2] that may lie within ``d`` of a sample (x0 + qx,
    y0 + qy): those in the 3 x 3 cells of side ``d`` around a sample's cell. A point nearer
    than ``d`` to a sample differs from it by less than one cell in each axis, so none of
    those is left out (a superset, exact for the rollouts' strict tests)."""
    if len(pts) == 0 or not d > 0.0 or not math.isfinite(d):
        return pts
    q = np.floor(np.stack([qx.ravel(), qy.ravel()], axis=1) / d).astype(np.int64)
    p = np.floor((pts - (x0, y0)) / d).astype(np.int64)
    span = int(max(np.abs(q).max(), np.abs(p).max())) + 2
    width = 2 * span + 1
    cells = np.unique((q[:, 0] + span) * width + (q[:, 1] + span))
    ring = (np.arange(-1, 2)[:, None] * width + np.arange(-1, 2)[None, :]).ravel()
    wanted = np.unique((cells[:, None] + ring[None, :]).ravel())
    return pts[np.isin((p[:, 0] + span) * width + (p[:, 1] + span), wanted)]


def _rollout_ttc(
    x0: float,
    y0: float,
    th0: float,
    v: float,
    w: float,
    scales: np.ndarray,
    steps: int,
    dt: float,
    pts: np.ndarray,
    r_static: float,
    movers: np.ndarray,
    r_moving: float,
    clear0: float,
    eps: float,
    prune_pairs: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """For each scale s, the rollout of (s v, s w): (time of first contact or inf, whether it
    ever gets closer than clear0 - eps), float[m] and bool[m].

    Only returns the rollouts can reach matter: a point farther than the contact radius plus
    clear0 - eps from every sample can neither be touched nor come closer than clear0 - eps. So
    those beyond max|s v| * horizon plus that from where the robot is are left out, then those
    outside the cells around the samples (:func:`_near_samples`): along walls and furniture
    that keeps a few dozen of many hundred returns, worth its cost when the batch would test
    more than ``prune_pairs`` (sample, return) pairs."""
    sc = np.asarray(scales, np.float64).reshape(-1, 1)
    k = np.arange(steps)
    th = th0 + (sc * w) * dt * k  # heading before each step [m, steps]
    step = sc * v * dt
    xs = x0 + np.cumsum(step * np.cos(th), axis=1)
    ys = y0 + np.cumsum(step * np.sin(th), axis=1)
    # the nearest squared distance at each step; the square roots come last (m x steps of them)
    best = None
    if len(pts):
        # a return farther than this from every sample is neither touched nor closer
        tol = r_static + (max(0.0, clear0 - eps) if math.isfinite(clear0) else 0.0)
        reach = float(np.abs(sc * v).max()) * steps * dt + tol
        near = pts[(pts[:, 0] - x0) ** 2 + (pts[:, 1] - y0) ** 2 < reach * reach]
        if xs.size * len(near) > prune_pairs:
            near = _near_samples(near, xs - x0, ys - y0, x0, y0, tol)
        if len(near):
            dx, dy = near[:, 0] - xs[..., None], near[:, 1] - ys[..., None]
            best = np.sqrt((dx * dx + dy * dy).min(axis=-1)) - r_static
    if len(movers):
        t = dt * (k + 1)[:, None]
        dx = movers[:, 0] + movers[:, 2] * t - xs[..., None]
        dy = movers[:, 1] + movers[:, 3] * t - ys[..., None]
        dm = np.sqrt((dx * dx + dy * dy).min(axis=-1)) - r_moving
        best = dm if best is None else np.minimum(best, dm)
    if best is None:  # nothing within reach
        return np.full(len(sc), math.inf), np.zeros(len(sc), dtype=np.bool_)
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


class Tracker:
    """Moving-object tracks from scan clusters (odom frame): state (x, y, vx, vy)."""

    def __init__(self, cfg: SafetyConfig) -> None:
        self.cfg = cfg
        self.reset()

    def reset(self) -> None:
        self.tracks = np.zeros((0, 4))
        self.seen = np.zeros(0)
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
        new = cents[~used]
        if len(new):
            self.tracks = np.vstack([self.tracks, np.hstack([new, np.zeros((len(new), 2))])])
            self.seen = np.concatenate([self.seen, np.full(len(new), stamp)])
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

    def observe(
        self, ranges: np.ndarray, angles: np.ndarray, pose: tuple[float, float, float], stamp: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Take one scan (robot-frame ranges/bearings) at the odom ``pose``: update the tracks;
        return (static returns float[n, 2], moving tracks float[m, 4]) in the odom frame."""
        r = np.asarray(ranges, np.float64)
        a = np.asarray(angles, np.float64) + pose[2]
        ok = np.isfinite(r)
        rf = np.where(ok, r, 0.0)  # no return / unknown: no point (the cluster pass skips them)
        pts = np.stack([pose[0] + rf * np.cos(a), pose[1] + rf * np.sin(a)], axis=1)
        tracks = self.tracker.update(pts, r, stamp)
        moving = tracks[np.hypot(tracks[:, 2], tracks[:, 3]) >= self.cfg.moving_speed]
        static = pts[ok]
        if len(moving) and len(static):
            # returns on a moving object are its, not static: they are predicted with the track
            dx = static[:, None, 0] - moving[None, :, 0]
            dy = static[:, None, 1] - moving[None, :, 1]
            keep = self.cfg.pedestrian_radius + self.cfg.cluster_gap
            static = static[(dx * dx + dy * dy).min(axis=1) > keep * keep]
        return static, moving

    def ttc(
        self,
        pose: tuple[float, float, float],
        v: float,
        w: float,
        static: np.ndarray,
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
        static: np.ndarray,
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
            static.reshape(-1, 2),
            cfg.radius + cfg.static_margin,
            moving.reshape(-1, 4),
            cfg.radius + cfg.pedestrian_radius + cfg.moving_margin,
            clear0,
            cfg.trap_epsilon,
            cfg.prune_pairs,
        )

    def clearance(
        self, pose: tuple[float, float, float], static: np.ndarray, moving: np.ndarray
    ) -> float:
        """Current distance to contact [m] (the smallest of static and moving margins)."""
        d2 = (static[:, 0] - pose[0]) ** 2 + (static[:, 1] - pose[1]) ** 2
        return self._clearance(pose, d2, moving)

    def _clearance(
        self, pose: tuple[float, float, float], static_d2: np.ndarray, moving: np.ndarray
    ) -> float:
        """:meth:`clearance` from the returns' squared distances to ``pose``."""
        cfg = self.cfg
        c = math.inf
        if len(static_d2):
            c = math.sqrt(float(static_d2.min())) - cfg.radius - cfg.static_margin
        if len(moving):
            d = float(np.min(np.hypot(moving[:, 0] - pose[0], moving[:, 1] - pose[1])))
            c = min(c, d - cfg.radius - cfg.pedestrian_radius - cfg.moving_margin)
        return c

    def filter(
        self,
        v: float,
        w: float,
        pose: tuple[float, float, float],
        static: np.ndarray,
        moving: np.ndarray,
    ) -> Verdict:
        """Scale the command (v, w) so no contact is predicted (see the module docstring)."""
        cfg = self.cfg
        # the squared distances of the returns serve both the clearance and the cut below
        d2 = (static[:, 0] - pose[0]) ** 2 + (static[:, 1] - pose[1]) ** 2
        clear0 = self._clearance(pose, d2, moving)
        # every rollout below is of (v, w) scaled by at most 1: returns beyond its reach (plus
        # the current clearance, for the first) are left out once here instead of in each
        reach = abs(v) * self._steps * cfg.dt_s + cfg.radius + cfg.static_margin + max(0.0, clear0)
        static = static[d2 < reach**2]
        ttc1, closer = self.ttc(pose, v, w, static, moving, clear0)
        if not closer:  # never trap the robot: moving away from everything is always allowed
            return Verdict(v, w, 1.0, "", ttc1, "")
        best = (1.0, "", "")
        for z in self._zones:
            if z.kind == "stop" and ttc1 < z.time_s:
                f = 0.0
            elif z.kind == "slowdown" and ttc1 < z.time_s:
                f = z.factor
            elif z.kind == "approach":
                f = self._approach_scale(pose, v, w, static, moving, z.time_s, ttc1)
            else:
                continue
            if f < best[0]:
                best = (f, z.kind, f"{z.kind}: contact predicted in {ttc1:.2f} s")
        f, kind, reason = best
        if not kind:
            return Verdict(v, w, 1.0, "", ttc1, "")
        resting_free = self.ttc(pose, 0.0, 0.0, static, np.zeros((0, 4)))[0] == np.inf
        if (
            f < 1.0
            and resting_free
            and self.ttc(pose, f * v, f * w, static, moving)[0] < ttc1 + 0.5 * self.cfg.dt_s
        ):
            # suppression would not delay the contact (something is heading into the robot):
            # take the scale that delays it most, preferring the faster on ties
            grid = np.linspace(1.0, 0.0, self.cfg.scales + 1)
            ttcs = self.ttcs(pose, v, w, grid, static, moving)[0]
            f = float(grid[int(np.argmax(ttcs))])
            if f == 1.0:
                return Verdict(v, w, 1.0, "", ttc1, "")
            reason += f"; scale {f:.2f} delays it most"
        self.interventions += 1
        # when stopped, keep the rotation: turning in place does not change a circle's clearance
        return Verdict(f * v, w if f == 0.0 else f * w, f, kind, ttc1, reason)

    def _approach_scale(
        self,
        pose: tuple[float, float, float],
        v: float,
        w: float,
        static: np.ndarray,
        moving: np.ndarray,
        t_min: float,
        ttc1: float,
    ) -> float:
        """The largest s in [0, 1] with ttc(s) >= t_min, to 2^-scales (``ttc1``: ttc(1), known
        already): the best of a coarse grid, then of a fine grid between it and the next coarse
        point (two batched passes instead of ``scales`` bisection steps, each a rollout)."""
        if ttc1 >= t_min:
            return 1.0
        coarse = 2 ** ((self.cfg.scales + 1) // 2)
        fine = 2**self.cfg.scales // coarse
        lo = self._largest_ok(pose, v, w, static, moving, t_min, np.arange(coarse) / coarse, 0.0)
        between = lo + np.arange(1, fine) / (coarse * fine)
        return self._largest_ok(pose, v, w, static, moving, t_min, between, lo)

    def _largest_ok(
        self,
        pose: tuple[float, float, float],
        v: float,
        w: float,
        static: np.ndarray,
        moving: np.ndarray,
        t_min: float,
        grid: np.ndarray,
        default: float,
    ) -> float:
        """The largest of ``grid``'s scales with ttc >= t_min (``default`` if none)."""
        ok = self.ttcs(pose, v, w, grid, static, moving)[0] >= t_min
        return float(grid[np.flatnonzero(ok)[-1]]) if ok.any() else default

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
    ) -> tuple[np.ndarray, np.ndarray]:
        """The scan's half of :meth:`step`, done as soon as scan and odometry are in (before
        the command): :meth:`observe`, starting afresh when time runs backwards."""
        self._restart_before(stamp)
        return self.observe(ranges, angles, pose, stamp)

    def decide(
        self,
        v: float,
        w: float,
        cmd_stamp: float,
        pose: tuple[float, float, float] | None,
        observed: tuple[np.ndarray, np.ndarray] | None,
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
