"""Safety filter core: speed suppression before the wheels.

Pipeline for each command (all geometry in the odom frame, SI units):

1. ``track``: the scan's returns are split into clusters (consecutive beams whose ranges jump
   less than ``cluster_gap``); small clusters (narrower than ``max_object_width``) are candidate
   moving objects, associated with existing tracks by a gated optimal assignment
   (``scipy.optimize.linear_sum_assignment``), their velocity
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

import numpy as np
from numba import njit
from scipy.optimize import linear_sum_assignment

from zenav.config import ROOT, load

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
    horizon_s, dt_s: rollout [s]. scales: how many speed scales are tried (bisection steps).
    cluster_gap [m], max_object_width [m], min_cluster_points: clustering. gate [m]: association
    distance per second of prediction (plus gate_min [m]). alpha, beta: tracker gains.
    moving_speed [m/s]: slower tracks count as static. track_timeout_s: a track not seen for
    this long is dropped. max_age_s: stale inputs [s]. trap_epsilon [m]: a rollout that never
    gets closer than the current clearance minus this passes. zones: see ``Zone``."""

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


@njit(cache=True)
def _rollout_ttc(
    x0: float,
    y0: float,
    th0: float,
    v: float,
    w: float,
    steps: int,
    dt: float,
    pts: np.ndarray,
    r_static: float,
    movers: np.ndarray,
    r_moving: float,
    clear0: float,
    eps: float,
) -> tuple[float, bool]:
    """(time of first contact or inf, whether the rollout ever gets closer than clear0 - eps)."""
    x, y, th = x0, y0, th0
    closer = False
    for k in range(1, steps + 1):
        x += v * math.cos(th) * dt
        y += v * math.sin(th) * dt
        th += w * dt
        t = k * dt
        cmin = np.inf
        for i in range(pts.shape[0]):
            dx, dy = pts[i, 0] - x, pts[i, 1] - y
            d = math.sqrt(dx * dx + dy * dy) - r_static
            if d < cmin:
                cmin = d
            if d < 0.0:
                return t, True
        for j in range(movers.shape[0]):
            px = movers[j, 0] + movers[j, 2] * t
            py = movers[j, 1] + movers[j, 3] * t
            dx, dy = px - x, py - y
            d = math.sqrt(dx * dx + dy * dy) - r_moving
            if d < cmin:
                cmin = d
            if d < 0.0:
                return t, True
        if cmin < clear0 - eps:
            closer = True
    return np.inf, closer


@njit(cache=True)
def _clusters(
    r: np.ndarray, gap: float, min_pts: int, max_width: float, xs: np.ndarray, ys: np.ndarray
) -> np.ndarray:
    """Centroids float[k, 2] (odom frame) of small clusters of consecutive finite returns."""
    n = r.shape[0]
    out = np.zeros((n, 2))
    k = 0
    i = 0
    while i < n:
        if not np.isfinite(r[i]):
            i += 1
            continue
        j = i
        while j + 1 < n and np.isfinite(r[j + 1]) and abs(r[j + 1] - r[j]) < gap:
            j += 1
        cnt = j - i + 1
        w = math.sqrt((xs[j] - xs[i]) ** 2 + (ys[j] - ys[i]) ** 2)
        if cnt >= min_pts and w <= max_width:
            sx, sy = 0.0, 0.0
            for q in range(i, j + 1):
                sx += xs[q]
                sy += ys[q]
            out[k, 0] = sx / cnt
            out[k, 1] = sy / cnt
            k += 1
        i = j + 1
    return out[:k]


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
            d = np.linalg.norm(pred[:, None, :] - cents[None, :, :], axis=-1)
            rows, cols = linear_sum_assignment(np.where(d > gate, 1e6, d))
            for ti, ci in zip(rows, cols, strict=True):
                if d[ti, ci] > gate:
                    continue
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
            near = np.linalg.norm(static[:, None, :] - moving[None, :, :2], axis=-1).min(1)
            static = static[near > self.cfg.pedestrian_radius + self.cfg.cluster_gap]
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
        cfg = self.cfg
        steps = max(1, int(round(cfg.horizon_s / cfg.dt_s)))
        return _rollout_ttc(
            pose[0],
            pose[1],
            pose[2],
            v,
            w,
            steps,
            cfg.dt_s,
            static.reshape(-1, 2),
            cfg.radius + cfg.static_margin,
            moving.reshape(-1, 4),
            cfg.radius + cfg.pedestrian_radius + cfg.moving_margin,
            clear0,
            cfg.trap_epsilon,
        )

    def clearance(
        self, pose: tuple[float, float, float], static: np.ndarray, moving: np.ndarray
    ) -> float:
        """Current distance to contact [m] (the smallest of static and moving margins)."""
        cfg = self.cfg
        c = np.inf
        if len(static):
            c = (
                float(np.min(np.hypot(static[:, 0] - pose[0], static[:, 1] - pose[1])))
                - cfg.radius
                - cfg.static_margin
            )
        if len(moving):
            c = min(
                c,
                float(np.min(np.hypot(moving[:, 0] - pose[0], moving[:, 1] - pose[1])))
                - cfg.radius
                - cfg.pedestrian_radius
                - cfg.moving_margin,
            )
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
        ttc1, closer = self.ttc(pose, v, w, static, moving, self.clearance(pose, static, moving))
        if not closer:  # never trap the robot: moving away from everything is always allowed
            return Verdict(v, w, 1.0, "", ttc1, "")
        best = (1.0, "", "")
        for z in self._zones:
            if z.kind == "stop" and ttc1 < z.time_s:
                f = 0.0
            elif z.kind == "slowdown" and ttc1 < z.time_s:
                f = z.factor
            elif z.kind == "approach":
                f = self._approach_scale(pose, v, w, static, moving, z.time_s)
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
            ttcs = [self.ttc(pose, g * v, g * w, static, moving)[0] for g in grid]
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
    ) -> float:
        """The largest s in [0, 1] with ttc(s) >= t_min (bisection)."""
        if self.ttc(pose, v, w, static, moving)[0] >= t_min:
            return 1.0
        lo, hi = 0.0, 1.0
        for _ in range(self.cfg.scales):
            mid = 0.5 * (lo + hi)
            if self.ttc(pose, mid * v, mid * w, static, moving)[0] >= t_min:
                lo = mid
            else:
                hi = mid
        return lo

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
        last = self.tracker.stamp
        if last is not None and cmd_stamp < last:
            self.reset()
        why = self.stale(cmd_stamp, scan_stamp, odom_stamp)
        if why or ranges is None or pose is None:
            self.interventions += 1
            return Verdict(0.0, 0.0, 0.0, "stale", -1.0, why or "missing input")
        assert scan_stamp is not None
        static, moving = self.observe(ranges, angles, pose, scan_stamp)
        return self.filter(v, w, pose, static, moving)
