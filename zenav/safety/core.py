"""Safety filter core: speed suppression before the wheels.

Pipeline for each command (all geometry in the odom frame, SI units):

1. ``track``: the scan's returns are split into clusters (consecutive beams whose ranges jump
   less than ``cluster_gap``); small clusters (narrower than ``max_object_width``) are candidate
   moving objects, associated with existing tracks by a gated optimal assignment
   (``lap.lapjv``: as many pairs within the gate as possible, the nearest of them), their velocity
   smoothed (alpha-beta filter). Nothing from the simulator's truth is used.
2. ``forward simulation``: the command is scaled by s in [0, 1] and rolled out over
   ``horizon_s`` on the exact unicycle's arc, sampled every ``dt_s``; contact is predicted
   against every static return and against the tracks moving faster than ``moving_speed`` at
   their predicted positions. ttc(s) is the time of the first sample in contact (inf if none
   within the horizon). A scaled command drives the same arc more slowly, so the times at
   which the arc passes the static returns are solved for once per command, in closed form
   (:func:`contact_intervals`), and every scale reads its contacts from them.
3. ``zones`` (one config block each, Nav2 collision monitor style): stop (ttc(1) < stop time ->
   factor 0), slowdown (ttc(1) < slowdown time -> factor <= slowdown factor), approach (the
   largest s with ttc(s) >= approach time). The most restrictive wins, by the explicit order
   ``ZONE_ORDER`` (lowest factor; ties by order).
4. ``no sitting duck``: when suppression would not delay the predicted contact (a pedestrian
   heading into the robot hits it stopped too), the scale that delays it most is taken.
5. ``never trap``: a command whose rollout never comes closer to anything than the robot is now
   passes unchanged; when stopped, the rotation is kept (a circular footprint's clearance does
   not change when it turns in place).
6. ``evade``: a pedestrian walks into a robot that stands still as readily as into one that
   drives. When even the filtered command, and stopping too (``evade.resting_hit``), are
   predicted into contact with a tracked object within ``evade.time_s`` (rolled out from the
   current twist within the robot's acceleration limits),
   the command of a lattice over the robot's limits that keeps farthest from contact over
   ``evade.horizon_s`` is sent instead (a distance to a tracked object t s ahead counts
   ``evade.discount_mps`` x t more: the nearer a prediction, the surer; clearances beyond
   ``evade.enough_m`` count alike; ties go to the command nearest the one asked for). A
   command that ``never trap`` lets through is never replaced.
7. ``slide`` (off unless ``slide.enabled``): among walls and furniture. Where the zones cut a
   forward command because a static return lies ahead (its first predicted contact is a static
   one), the command nearest the one asked for, of forward speeds ``slide.scales`` x v and
   ``slide.w_steps`` turn rates over the robot's limits, that keeps clear of everything for
   ``slide.time_s`` (rolled out from the current twist, as the evade stage's candidates) is
   sent instead, when it is nearer the one asked for than the zones' verdict: the robot turns
   along a desk rather than stopping in front of it.
8. ``stale``: a scan or odometry older than ``max_age_s`` relative to the command stops the
   robot with the reason.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import lap
import numpy as np

from zenav.config import ROOT, load
from zenav.perception.core import PerceptionConfig
from zenav.policy.features import MoverTest, in_runs, ray_reach, seen_through
from zenav.sim.robot import RobotProfile, load_robot

#: Association cost of a track-cluster pair beyond the gate: more than any sum of pairs within
#: it [m], so the assignment first matches as many gated pairs as it can.
GATED_COST = 1e6
#: Guards divisions by a length [m] or its square.
_TINY = 1e-12
#: A circle fit's 2 x 2 normal matrix with determinant over squared trace at or below this is
#: singular (its points all pull along one line): that cluster takes no step.
_WELL_POSED = 1e-6

#: Which of a scan's returns asked about (bool[k], of :class:`Returns`) moved into free space
#: (bool[k]).
MovedTest = Callable[[np.ndarray], np.ndarray]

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
class Evade:
    """The evade stage (see the module docstring). enabled: off leaves the filter a pure speed
    scaler. time_s [s]: trigger. v_steps, w_steps: the lattice, from the robot's v_min to v_max
    and -w_max to w_max. enough_m [m]: a true clearance (no margins) beyond this is clear
    enough. resolution_m [m]: clearances are compared to this. resting_hit: evade only when
    stopping would be walked into too (else the zones' stop serves); off, whenever the
    filtered command runs into a tracked object. horizon_s [s]: the lattice's commands are
    scored over this much of their rollouts (at most the filter's horizon). discount_mps
    [m/s]: a predicted distance to a tracked object t seconds ahead counts this x t larger
    (pedestrians steer: the farther ahead, the less a constant-velocity prediction holds)."""

    enabled: bool = True
    time_s: float = 2.0
    v_steps: int = 5
    w_steps: int = 5
    enough_m: float = 0.3
    resolution_m: float = 0.01
    resting_hit: bool = True
    horizon_s: float = 1.5
    discount_mps: float = 0.2

    def validate(self) -> None:
        if self.time_s <= 0 or self.v_steps < 2 or self.w_steps < 2:
            raise ValueError("evade needs time_s > 0 and at least 2 v_steps and w_steps")
        if self.enough_m <= 0 or self.resolution_m <= 0:
            raise ValueError("evade enough_m and resolution_m must be > 0")
        if self.horizon_s <= 0 or self.discount_mps < 0:
            raise ValueError("evade needs horizon_s > 0 and discount_mps >= 0")


@dataclass(frozen=True)
class Slide:
    """The slide stage (see the module docstring). enabled: off leaves the zones' verdict
    among walls and furniture. scales: forward
    speed shares of the command tried, each with w_steps turn rates from -w_max to w_max.
    time_s [s]: a candidate must be predicted clear of contact (margins included) this long
    (at most the filter's horizon). blind_m [m]: with a return read within this of the
    lidar's minimum range the stage stands down (nearer surfaces read that range: the
    distance to them is unknown)."""

    enabled: bool = False
    scales: list[float] = field(default_factory=lambda: [1.0, 0.75, 0.5, 0.25])
    w_steps: int = 9
    time_s: float = 1.5
    blind_m: float = 0.05

    def validate(self) -> None:
        if not self.scales or any(not 0.0 < s <= 1.0 for s in self.scales):
            raise ValueError("slide scales must be a non-empty list of shares in (0, 1]")
        if self.w_steps < 2 or self.time_s <= 0 or self.blind_m < 0:
            raise ValueError("slide needs at least 2 w_steps, time_s > 0 and blind_m >= 0")


@dataclass(frozen=True)
class SafetyConfig:
    """radius: footprint [m]. static_margin, moving_margin: extra clearance to static returns
    and to tracked objects [m]. pedestrian_radius: assumed radius of a tracked object [m].
    centre_fit_iters: Gauss-Newton steps fitting that circle to a cluster's returns (0: its
    centre a radius behind the nearest return, on the centroid's bearing).
    horizon_s, dt_s: rollout [s]. scales: the approach zone's speed scale is found to 2^-scales
    (two batched grids); the no-sitting-duck search tries scales + 1 evenly spaced scales.
    cluster_gap [m], max_object_width [m], min_cluster_points: clustering. gate [m]: association
    distance per second of prediction (plus gate_min [m]). alpha, beta: tracker gains.
    moving_speed [m/s]: slower tracks count as static. track_timeout_s: a track not seen for
    this long is dropped. max_age_s: stale inputs [s]. trap_epsilon [m]: a rollout that never
    gets closer than the current clearance minus this passes. zones: see ``Zone``. robot: the
    profile (config/robots/<robot>.yaml) whose limits commands are held to (as its driver
    holds them, curvature kept) and the evade stage keeps to (:func:`guarding` puts another
    robot's profile and footprint in place). evade: see
    ``Evade``. free_space_test: a fast track is moving only if its returns moved into space an
    earlier scan saw free (``movers``, :func:`zenav.policy.features.moved_in`) within the last
    ``mover_hold_s`` [s]; among furniture the view of a corner or a leg slides as the robot
    drives, and its cluster's track seems to move while nothing does."""

    radius: float = 0.2
    static_margin: float = 0.05
    moving_margin: float = 0.15
    pedestrian_radius: float = 0.25
    centre_fit_iters: int = 3
    horizon_s: float = 2.0
    dt_s: float = 0.1
    scales: int = 8
    cluster_gap: float = 0.3
    max_object_width: float = 1.0
    min_cluster_points: int = 2
    gate: float = 2.0
    gate_min: float = 0.5
    alpha: float = 0.7
    beta: float = 0.4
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
    robot: str = "sim"
    evade: Evade = field(default_factory=Evade)
    slide: Slide = field(default_factory=Slide)
    free_space_test: bool = True
    movers: MoverTest = field(default_factory=lambda: MoverTest(distance=6.0))
    mover_hold_s: float = 1.0

    @property
    def contact_static(self) -> float:
        """Centre distance [m] within which a static return is too near (with the margin)."""
        return self.radius + self.static_margin

    @property
    def contact_walker(self) -> float:
        """Centre distance [m] at which the robot touches a tracked object (no margin)."""
        return self.radius + self.pedestrian_radius

    @property
    def contact_moving(self) -> float:
        """Centre distance [m] within which a tracked object is too near (with the margin)."""
        return self.contact_walker + self.moving_margin


def load_safety_config(path: str = "config/safety.yaml") -> SafetyConfig:
    return load(SafetyConfig, ROOT / path)


def guarding(
    cfg: SafetyConfig, pcfg: PerceptionConfig, robot: RobotProfile
) -> tuple[SafetyConfig, PerceptionConfig]:
    """The filter's config and the scan adapter's for guarding ``robot``: its profile's limits
    and footprint, and returns read from its lidar's minimum range on (the policies' geometry
    reads every nearer return at its own minimum, which may lie beyond this robot's margin)."""
    return (
        replace(cfg, robot=robot.name, radius=robot.radius),
        replace(pcfg, range_min=min(pcfg.range_min, robot.lidar_range_min)),
    )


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


#: [m] the slack a bound keeps to rounding, where it must hold whenever the exact test would
_SURE_M = 1e-9

#: Below this turn rate [rad/s] a rollout is a straight line (the arc's radius would be beyond
#: any return; over the horizon the two differ by less than a nanometre).
STRAIGHT_W = 1e-9


def arc_points(
    x0: float, y0: float, th0: float, v: float, w: float, u: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Positions after driving (v, w) from (x0, y0, th0) for times ``u`` [s] (any shape): the
    exact unicycle's arc, as the simulator moves the robot: the chord of angle w u, of length
    (2 v / w) sin(w u / 2), which keeps its precision as w goes to 0."""
    half = 0.5 * w * np.asarray(u, np.float64)
    chord = v * np.asarray(u, np.float64) if w == 0.0 else (2.0 * v / w) * np.sin(half)
    return x0 + chord * np.cos(th0 + half), y0 + chord * np.sin(th0 + half)


def nearest_sq(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """float[a]: the squared distance [m^2] from each of the points ``p`` float[a, 2] to the
    nearest of ``q`` float[b, 2] (b > 0). As |p - q|^2 = |p|^2 + |q|^2 - 2 p.q, one matrix
    product for all pairs, about one of ``q`` (so nothing large cancels: the same as the
    pairs' differences to about 1e-14 m^2), laid out shorter set first and reduced along its
    rows' long axis (numpy reduces across a few rows, or along long ones, far faster than along
    short ones)."""
    o = q[0]
    pr, qr = p - o, q - o
    q2 = qr[:, 0] * qr[:, 0] + qr[:, 1] * qr[:, 1]
    if len(q) <= len(p):
        g = (-2.0 * qr) @ pr.T  # [b, a]
        g += q2[:, None]
        m = g.min(axis=0)
    else:
        g = pr @ (-2.0 * qr.T)  # [a, b]
        g += q2
        m = g.min(axis=1)
    return np.maximum(m + (pr[:, 0] * pr[:, 0] + pr[:, 1] * pr[:, 1]), 0.0)


def contact_intervals(
    pose: tuple[float, float, float],
    v: float,
    w: float,
    pts: np.ndarray,
    radius: float,
    horizon: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The times u in [0, ``horizon``] at which the robot, driving (v, w) from ``pose`` on its
    exact arc, has its centre nearer than ``radius`` to one of ``pts`` float[n, 2]: open
    intervals (lo, hi), float[k] each, at most a few per point (the arc may come round again);
    a point near the whole rollout gives (-inf, inf).

    Scaling (v, w) by s drives the same arc s times slower, so these intervals answer every
    scale: scale s is at u = s t at time t, and it touches a point at its rollout step k iff
    s k dt lies in one of them. Each point's interval comes in closed form: on a line, a
    quadratic's roots; on a circle of radius |R| = |v / w|, the arc of the circle within
    ``radius`` of the point, of half angle alpha with 1 - cos(alpha) = (radius^2 - (d - |R|)^2)
    / (2 |R| d), d the point's distance from the circle's centre, written so that nothing
    cancels as R grows (it tends to the line's answer)."""
    if radius <= 0.0 or not len(pts):
        return np.zeros(0), np.zeros(0)
    ex, ey = pts[:, 0] - pose[0], pts[:, 1] - pose[1]
    c, s = math.cos(pose[2]), math.sin(pose[2])
    eh = ex * c + ey * s  # ahead of the robot [m]
    en = ey * c - ex * s  # to its left [m]
    r2 = radius * radius
    if v == 0.0:  # at rest for the whole rollout
        k = int((ex * ex + ey * ey < r2).sum())
        return np.full(k, -math.inf), np.full(k, math.inf)
    if abs(w) < STRAIGHT_W:
        g = r2 - en * en
        ok = g > 0.0
        half = np.sqrt(g[ok])
        a, b = (eh[ok] - half) / v, (eh[ok] + half) / v
        lo, hi = np.minimum(a, b), np.maximum(a, b)
    else:
        R = v / w  # signed: the circle's centre lies R to the robot's left
        big = ex * ex + ey * ey - 2.0 * R * en  # d^2 - R^2
        sq = np.sqrt(np.maximum(1.0 + big / (R * R), 0.0))  # d / |R|
        q = big / (abs(R) * (1.0 + sq))  # d - |R|
        g = r2 - q * q
        ok = g > 0.0
        if not ok.any():  # most often: the circle passes within reach of none
            return np.zeros(0), np.zeros(0)
        g, sq, eh, en = g[ok], sq[ok], eh[ok], en[ok]
        # 1 - cos(alpha); a point at the very centre sees the whole circle or none of it
        omk = np.full(len(g), np.inf)
        np.divide(g, 2.0 * R * R * sq, out=omk, where=sq > 0.0)
        alpha = 2.0 * np.arcsin(np.sqrt(np.minimum(omk * 0.5, 1.0)))
        sg = math.copysign(1.0, R)
        # the point's angle round the centre ahead of the robot's, in the direction of travel
        delta = np.arctan2(sg * eh, abs(R) - sg * en) * math.copysign(1.0, w)
        aw = abs(w)
        laps = np.arange(int(aw * horizon / (2.0 * math.pi)) + 2)[:, None] * (2.0 * math.pi)
        whole = alpha >= math.pi
        lo = np.where(whole, -math.inf, (delta - alpha + laps) / aw).ravel()
        hi = np.where(whole, math.inf, (delta + alpha + laps) / aw).ravel()
    keep = (hi > 0.0) & (lo < horizon)
    return lo[keep], hi[keep]


def first_steps(
    intervals: tuple[np.ndarray, np.ndarray], scales: np.ndarray, steps: int, dt: float
) -> np.ndarray:
    """For each of ``scales``, the first rollout step k (1-based: at time k dt) whose progress
    s k dt falls in one of ``intervals``; steps + 1 where none does. int[m]."""
    lo, hi = intervals
    sc = np.asarray(scales, np.float64).reshape(-1)
    out = np.full(len(sc), steps + 1, np.int64)
    if not len(lo):
        return out
    rest = sc <= 0.0
    if rest.any():  # at rest every sample is the start
        out[rest] = 1 if ((lo < 0.0) & (hi > 0.0)).any() else steps + 1
    if not rest.all():
        step = (sc[~rest] * dt)[:, None]  # progress per rollout step
        k = np.maximum(np.floor(lo / step) + 1.0, 1.0)  # the first sample past lo
        hit = (k * step < hi) & (k <= steps)
        out[~rest] = np.where(hit, k, steps + 1).min(axis=1)
    return out


@dataclass(frozen=True)
class Returns:
    """A scan's returns in the odom frame, in beam order: the beams that have one int[k]
    (ascending), their ranges float[k] [m] and positions ``xy`` float[k, 2] [m], of a scan of
    ``beams`` beams; ``x`` and ``y`` float[k] are those positions' columns, each contiguous
    (numpy gathers and reduces them some twice as fast as strided columns). A beam without a
    return (none in range, unknown) has no entry."""

    beam: np.ndarray
    r: np.ndarray
    xy: np.ndarray
    beams: int
    x: np.ndarray
    y: np.ndarray


def scan_returns(
    ranges: np.ndarray, angles: np.ndarray, pose: tuple[float, float, float]
) -> Returns:
    """A robot-frame scan (ranges, bearings) at the odom ``pose`` -> its :class:`Returns`."""
    r = np.asarray(ranges, np.float64)
    beam = np.flatnonzero(np.isfinite(r))
    rb = r[beam]
    a = np.asarray(angles, np.float64)[beam] + pose[2]
    x, y = pose[0] + rb * np.cos(a), pose[1] + rb * np.sin(a)
    xy = np.empty((len(beam), 2))
    xy[:, 0], xy[:, 1] = x, y
    return Returns(beam, rb, xy, len(r), x, y)


def _clusters(
    ret: Returns,
    gap: float,
    min_pts: int,
    max_width: float,
    at: tuple[float, float],
    radius: float,
    moved: MovedTest | None = None,
    fit_iters: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """(Centres float[k, 2] (odom frame), whether any of its returns moved in bool[k]: those
    ``moved`` flags, asked about the returns of these clusters alone (none without it)) of small
    clusters of the returns ``ret``: runs of consecutive beams whose ranges jump less than
    ``gap`` from one to the next, at least ``min_pts`` long and no wider than ``max_width`` end
    to end. The scan sees only the near side of an object, so its centre is put ``radius``
    behind the nearest return, on the bearing of the returns' centroid from the sensor at
    ``at`` (the centroid itself lies about a radius short of a pedestrian's centre, toward the
    robot). With ``fit_iters`` > 0 that centre then starts as many Gauss-Newton steps fitting
    a circle of ``radius`` to the cluster's returns (:func:`fit_circles`): where part of the
    object is hidden, or its cluster's edge is another's, the centroid's bearing is off, and
    the arc still lies on the circle."""
    none = np.zeros((0, 2)), np.zeros(0, bool)
    r, xs, ys = ret.r, ret.x, ret.y
    if not len(r):
        return none
    # a run starts at the first return, after a beam without one, and where the range jumps
    start = np.empty(len(r), bool)
    start[0] = True
    b = ret.beam
    np.logical_or(b[1:] - b[:-1] != 1, np.abs(r[1:] - r[:-1]) >= gap, out=start[1:])
    first = np.flatnonzero(start)
    last = np.empty_like(first)
    last[:-1] = first[1:] - 1
    last[-1] = len(r) - 1
    cnt = last - first + 1
    width = np.hypot(xs[last] - xs[first], ys[last] - ys[first])
    keep = (cnt >= min_pts) & (width <= max_width)
    ck = cnt[keep]
    if not len(ck):
        return none
    cx = np.add.reduceat(xs, first)[keep] / ck - at[0]
    cy = np.add.reduceat(ys, first)[keep] / ck - at[1]
    near = np.minimum.reduceat(r, first)[keep] + radius
    norm = np.hypot(cx, cy)
    norm[norm == 0.0] = 1.0
    mine = np.repeat(keep, cnt)  # the returns of the clusters kept
    flagged = np.zeros(len(ck), bool)
    if moved is not None:
        flagged = np.logical_or.reduceat(moved(mine), first)[keep]
    scale = near / norm
    cents = np.empty((len(ck), 2))
    cents[:, 0] = at[0] + cx * scale
    cents[:, 1] = at[1] + cy * scale
    if fit_iters > 0:
        cents = fit_circles(ret.xy[mine], ck, cents, radius, fit_iters)
    return cents, flagged


def fit_circles(
    pts: np.ndarray, counts: np.ndarray, cents: np.ndarray, radius: float, iters: int
) -> np.ndarray:
    """The centres float[k, 2] of circles of ``radius`` fitted (least squares on the points'
    distances from the circle) to the points float[n, 2] of k clusters (in order, ``counts``
    int[k] >= 1 points each), from ``cents`` float[k, 2], in ``iters`` Gauss-Newton steps. A
    cluster steps only where its normal equations are well posed (points that do not all pull
    along one line), and at most ``radius`` a step: a fit starts a radius behind the near
    surface, and a good one stays near.

    In complex numbers (a point p, a centre c, d = c - p, u = d / |d|): the normal matrix
    sum(u u^T) has trace N (the cluster's count, unit u) and, from S2 = sum(u^2), a - e =
    Re S2, 2 b = Im S2; the gradient sum(u (|d| - radius)) is N c - sum(p) - radius sum(u).
    So a step needs two complex sums a cluster, one reduction of the points for both."""
    # (x, y) rows as complex numbers: the same memory read as complex128
    p = np.ascontiguousarray(pts, np.float64).view(np.complex128).ravel()
    c = np.array(cents, np.float64).view(np.complex128).ravel()
    starts = np.cumsum(counts) - counts
    n = counts.astype(np.float64)
    n2 = n * n
    sum_p = np.add.reduceat(p, starts)
    # the determinant is (N^2 - |S2|^2) / 4, the squared trace N^2
    ill = 4.0 * _WELL_POSED * n2
    sums = np.empty((len(p), 2), complex)  # u and u^2 of each point
    u, u2 = sums[:, 0], sums[:, 1]
    for _ in range(iters):
        d = np.repeat(c, counts) - p
        dist = np.abs(d)
        np.maximum(dist, _TINY, out=dist)
        np.divide(d, dist, out=u)
        np.multiply(u, u, out=u2)
        s1, s2 = np.add.reduceat(sums, starts, axis=0).T
        g = n * c - sum_p - radius * s1
        q = n2 - (s2.real * s2.real + s2.imag * s2.imag)
        q[q <= ill] = np.inf  # ill posed: no step
        # the Newton step -H^-1 g, with H^-1 = adj(H) / det and adj(H) g = (N g - S2 conj(g)) / 2
        step = (s2 * g.conj() - n * g) * (2.0 / q)
        length = np.abs(step)
        np.maximum(length, radius, out=length)
        c += step * (radius / length)
    return c.view(np.float64).reshape(-1, 2)


class Tracker:
    """Moving-object tracks from scan clusters (odom frame): state (x, y, vx, vy) float[m, 4],
    when each was last seen float[m] and when its returns last moved into free space float[m]
    [s], and where each was first seen ``origin`` float[m, 2] (the low level's crowd switch
    asks how far a track went)."""

    def __init__(self, cfg: SafetyConfig) -> None:
        self.cfg = cfg
        self.reset()

    def reset(self) -> None:
        self.tracks = np.zeros((0, 4))
        self.seen = np.zeros(0)
        self.origin = np.zeros((0, 2))
        self.moved_at = np.zeros(0)
        self.stamp: float | None = None

    def update(
        self,
        ret: Returns,
        stamp: float,
        at: tuple[float, float],
        moved: MovedTest | None = None,
    ) -> np.ndarray:
        """Update with a scan's returns seen from ``at`` (the sensor's odom position) at
        ``stamp``; ``moved`` flags which of the returns it is asked about (the candidate
        clusters') moved into free space (:meth:`SafetyFilter._moved_in`); return the tracks
        float[m, 4]."""
        cfg = self.cfg
        cents, flagged = _clusters(
            ret,
            cfg.cluster_gap,
            cfg.min_cluster_points,
            cfg.max_object_width,
            at,
            cfg.pedestrian_radius,
            moved,
            cfg.centre_fit_iters,
        )
        dt = 0.0 if self.stamp is None else max(0.0, stamp - self.stamp)
        self.stamp = stamp
        pred = self.tracks[:, :2] + self.tracks[:, 2:] * dt
        self.tracks[:, :2] = pred  # the unmatched coast; the matched move on from it below
        used = np.zeros(len(cents), bool)
        keep = np.zeros(len(self.tracks), bool)
        gate = cfg.gate_min + cfg.gate * dt
        if len(self.tracks) and len(cents):
            dx, dy = pred[:, :1] - cents[:, 0], pred[:, 1:] - cents[:, 1]
            d = np.sqrt(dx * dx + dy * dy)
            # the most pairs within the gate, and of those the nearest (pairs beyond the gate
            # cost more than any set of pairs within it, and are dropped after)
            # square for the solver: padded rows and columns (a constant cost) pair off the
            # tracks or clusters left over, which are then unmatched
            cost = np.zeros((max(d.shape),) * 2)
            cost[: d.shape[0], : d.shape[1]] = np.where(d > gate, GATED_COST, d)
            col_of = lap.lapjv(cost, return_cost=False)[0][: d.shape[0]]
            col_of[col_of >= d.shape[1]] = -1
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
            self.moved_at[ti[flagged[ci]]] = stamp
        alive = keep | (stamp - self.seen <= cfg.track_timeout_s)
        if not alive.all():
            self.tracks = self.tracks[alive]
            self.seen = self.seen[alive]
            self.origin = self.origin[alive]
            self.moved_at = self.moved_at[alive]
        fresh = ~used
        new = cents[fresh]
        if len(new):
            self.moved_at = np.concatenate(
                [self.moved_at, np.where(flagged[fresh], stamp, -math.inf)]
            )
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
        #: (ray_reach float[1, beams], pose) of the last scans, oldest first, for the
        #: free-space test
        self._history: list[tuple[np.ndarray, np.ndarray]] = []
        self._zones = sorted(cfg.zones, key=lambda z: ZONE_ORDER.index(z.kind))
        #: the full command's scale, then the fixed scales of the zones that have one
        fixed = [0.0 if z.kind == "stop" else z.factor for z in self._zones if z.kind != "approach"]
        self._zone_scales = list(dict.fromkeys([1.0, *fixed]))
        self._steps = max(1, round(cfg.horizon_s / cfg.dt_s))  # rollout steps
        self.robot = load_robot(cfg.robot)
        self._evade_steps = min(self._steps, max(1, round(cfg.evade.horizon_s / cfg.dt_s)))
        ev = cfg.evade
        self._lattice = np.stack(
            np.meshgrid(
                np.linspace(self.robot.v_min, self.robot.v_max, ev.v_steps),
                np.linspace(-self.robot.w_max, self.robot.w_max, ev.w_steps),
                indexing="ij",
            ),
            axis=-1,
        ).reshape(-1, 2)
        rb, dt = self.robot, cfg.dt_s
        #: the evade stage's candidates: the filtered command (row 0, set per call), the
        #: lattice, then stopping
        self._cands = np.vstack([np.zeros((1, 2)), self._lattice, np.zeros((1, 2))])
        #: per rollout step (x dt): the command limits (v, w) float[2, 1, 1], and how far the
        #: twist can move toward a command after k steps float[2, 1, steps]
        self._limits = (
            np.array([rb.v_min, -rb.w_max])[:, None, None] * dt,
            np.array([rb.v_max, rb.w_max])[:, None, None] * dt,
        )
        k = np.arange(1, self._steps + 1)
        self._twist_reach = np.stack([k * rb.a_max * dt, k * rb.alpha_max * dt])[:, None, :] * dt
        self._times = dt * k  # each rollout step's time [s]
        #: the rollout steps before the evade stage's trigger time
        self._evade_soon = int((self._times < ev.time_s).sum())
        #: how much speed [m/s] braking takes off by each of those steps
        self._braked = k[: self._evade_soon] * rb.a_max * dt
        #: the fastest the evade stage's rollouts drive [m/s] (from a twist within the limits)
        self._evade_speed = max(rb.v_max, -rb.v_min)
        sl = cfg.slide
        #: the slide stage's candidates (share of v, turn rate) and the steps they must keep
        #: clear (a contact first at step k + 1 or later)
        self._slide_cands = np.stack(
            np.meshgrid(sl.scales, np.linspace(-rb.w_max, rb.w_max, sl.w_steps), indexing="ij"),
            axis=-1,
        ).reshape(-1, 2)
        self._slide_clear = min(self._steps, round(sl.time_s / dt))

    def reset(self) -> None:
        self.tracker.reset()
        self.interventions = 0
        self._history = []

    def _moved_in(
        self, r: np.ndarray, angles: np.ndarray, ret: Returns, pose: tuple[float, float, float]
    ) -> MovedTest | None:
        """Keep this scan (ranges ``r`` at bearings ``angles``, its returns ``ret``) for the
        free-space test; return the test of its returns against the scan ``movers.lag`` ticks
        before: given the returns to test bool[k], which of them moved into free space bool[k]
        (None until there is an earlier scan, or with the test off). Only the candidate
        clusters' returns are ever asked about: their flags are all the tracker reads."""
        if not self.cfg.free_space_test:
            return None
        lag = self.cfg.movers.lag
        # no return (inf): seen free to the lidar's range; unknown (NaN): no evidence of it
        seen = np.where(np.isnan(r), 0.0, np.minimum(r, self.robot.lidar_range_max))
        self._history.append((ray_reach(seen[None]), np.asarray(pose, np.float64)))
        del self._history[: -(lag + 1)]
        if len(self._history) <= lag:
            return None
        reach, (ox, oy, oth) = self._history[0]
        a0 = float(angles[0])
        inc = float(angles[1] - angles[0]) if len(angles) > 1 else 2.0 * math.pi
        movers = self.cfg.movers
        within = ret.r <= movers.distance

        def test(ask: np.ndarray) -> np.ndarray:
            sel = np.flatnonzero(ask & within)
            hit = np.zeros((1, ret.beams), bool)
            if len(sel):
                dx, dy = ret.x[sel] - ox, ret.y[sel] - oy
                hit[0, ret.beam[sel]] = seen_through(dx, dy, reach, 0, oth, a0, inc, movers.margin)
            return in_runs(hit, movers.run)[0, ret.beam]

        return test

    def observe(
        self, ranges: np.ndarray, angles: np.ndarray, pose: tuple[float, float, float], stamp: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Take one scan (robot-frame ranges/bearings) at the odom ``pose``: update the tracks;
        return (the static returns float[n, 2], the moving tracks float[m, 4]) in the odom
        frame."""
        r = np.asarray(ranges, np.float64)
        ang = np.asarray(angles, np.float64)
        ret = scan_returns(r, ang, pose)
        moved = self._moved_in(r, ang, ret, pose)
        tracks = self.tracker.update(ret, stamp, (pose[0], pose[1]), moved)
        fast = np.hypot(tracks[:, 2], tracks[:, 3]) >= self.cfg.moving_speed
        if self.cfg.free_space_test:
            fast &= stamp - self.tracker.moved_at <= self.cfg.mover_hold_s
        moving = tracks[fast]
        static = ret.xy
        if len(moving) and len(static):
            # returns on a moving object are its, not static: they are predicted with the track
            keep = self.cfg.pedestrian_radius + self.cfg.cluster_gap
            static = static[nearest_sq(static, moving[:, :2]) > keep * keep]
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
        r = _Rollouts(self, pose, v, w, static, moving)
        t = float(r.ttcs([1.0])[0])
        return t, math.isfinite(t) or r.closer(clear0 - self.cfg.trap_epsilon)

    def ttcs(
        self,
        pose: tuple[float, float, float],
        v: float,
        w: float,
        scales: np.ndarray,
        static: np.ndarray,
        moving: np.ndarray,
    ) -> np.ndarray:
        """Time to contact [s] (inf if none) of (s v, s w) for each of ``scales``."""
        return _Rollouts(self, pose, v, w, static, moving).ttcs(scales)

    def clearance(
        self, pose: tuple[float, float, float], static: np.ndarray, moving: np.ndarray
    ) -> float:
        """Current distance to contact [m] (the smallest of static and moving margins)."""
        return min(self._static_clearance(pose, static)[2], self._moving_clearance(pose, moving))

    def _static_clearance(
        self, pose: tuple[float, float, float], static: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, float]:
        """(the static returns float[n, 2], their squared distances to ``pose`` [m^2], the
        distance to contact with the nearest [m], inf if none)."""
        pts = np.asarray(static, np.float64).reshape(-1, 2)
        d2 = (pts[:, 0] - pose[0]) ** 2 + (pts[:, 1] - pose[1]) ** 2
        near = math.sqrt(float(d2.min())) if len(d2) else math.inf
        return pts, d2, near - self.cfg.contact_static

    def _moving_clearance(self, pose: tuple[float, float, float], moving: np.ndarray) -> float:
        """Distance to contact with the nearest tracked moving object [m] (inf if none)."""
        if not len(moving):
            return math.inf
        dx, dy = moving[:, 0] - pose[0], moving[:, 1] - pose[1]
        return math.sqrt(float(np.minimum.reduce(dx * dx + dy * dy))) - self.cfg.contact_moving

    def filter(
        self,
        v: float,
        w: float,
        pose: tuple[float, float, float],
        static: np.ndarray,
        moving: np.ndarray,
        twist: tuple[float, float] = (0.0, 0.0),
    ) -> Verdict:
        """Scale the command (v, w) so no contact is predicted, and evade what would walk into
        it anyway, from the current ``twist`` (v [m/s], w [rad/s]; see the module
        docstring). A command beyond the robot's limits is first brought within them as its
        driver does, curvature kept: the rollouts predict what the wheels will drive."""
        v, w = self.robot.clamp(v, w)
        near = self._static_clearance(pose, static)  # both stages start from it
        # and from the tracked objects' predicted centres, with their squared distances from
        # the pose float[m, steps] (the bounds that let both stages skip what cannot touch)
        pred = self._predicted(moving)
        dx, dy = pred[0][:, 0] - pose[0], pred[1][:, 0] - pose[1]
        apart = dx * dx + dy * dy
        verdict, keeps_clear = self._suppress(v, w, pose, near, moving, pred, apart)
        if keeps_clear:
            return verdict
        if self.cfg.evade.enabled and len(moving):
            evaded = self._evade(v, w, verdict, pose, near, pred, apart, twist)
            if evaded is not None:
                if not verdict.intervened:
                    self.interventions += 1
                return evaded
        if self.cfg.slide.enabled and verdict.intervened and v > 0.0:
            slid = self._slide(v, w, verdict, pose, near, pred, twist)
            if slid is not None:
                return slid
        return verdict

    def _slide(
        self,
        v: float,
        w: float,
        verdict: Verdict,
        pose: tuple[float, float, float],
        near: tuple[np.ndarray, np.ndarray, float],
        pred: tuple[np.ndarray, np.ndarray],
        twist: tuple[float, float],
    ) -> Verdict | None:
        """Stage 7: the candidate command nearest (v, w) that keeps clear for ``slide.time_s``,
        where the zones cut (v, w) for a static return (the :meth:`_static_clearance` ``near``,
        the tracked objects' :meth:`_predicted` centres ``pred``), each rolled out from the
        current ``twist`` as the simulator steps it (:meth:`_ramp`: a turn away takes time to
        build up); None to keep the verdict."""
        cfg, rb = self.cfg, self.robot
        if near[2] <= rb.lidar_range_min + cfg.slide.blind_m - cfg.contact_static:
            # a return read at about the lidar's minimum range may lie nearer: how near is
            # unknown, and a turn at speed could run into it
            return None
        cands = np.vstack([[v, w], self._slide_cands * np.array([v, 1.0])])
        xs, ys = self._ramp(pose, twist, cands)  # [c, steps]
        ds, dm = self._distances(xs, ys, self._within_reach(near), pred)
        touch = self._margin_clearance(ds, dm) < 0.0
        first = np.where(touch.any(axis=1), touch.argmax(axis=1), touch.shape[1])
        # the command's own first contact must be a static return's, no tracked object's
        if first[0] == touch.shape[1] or (dm[0, : first[0] + 1] < cfg.contact_moving).any():
            return None
        ok = np.flatnonzero(first[1:] >= self._slide_clear) + 1
        if not len(ok):
            return None
        off = self._offset(cands[ok, 0], cands[ok, 1], v, w)
        best = int(ok[np.argmin(off)])
        if off.min() >= self._offset(verdict.v, verdict.w, v, w):
            return None
        sv, sw = (float(c) for c in cands[best])
        return Verdict(
            sv,
            sw,
            sv / v,
            "slide",
            verdict.ttc,
            f"slide: {verdict.reason}; ({sv:.2f}, {sw:.2f}) keeps clear {cfg.slide.time_s:.1f} s",
        )

    def _suppress(
        self,
        v: float,
        w: float,
        pose: tuple[float, float, float],
        near: tuple[np.ndarray, np.ndarray, float],
        moving: np.ndarray,
        pred: tuple[np.ndarray, np.ndarray],
        apart: np.ndarray,
    ) -> tuple[Verdict, bool]:
        """Stages 1-5, given the static returns' :meth:`_static_clearance` ``near``, the
        tracked objects' :meth:`_predicted` centres ``pred`` and their squared distances from
        ``pose`` ``apart``: (the command scaled by the zones, whether it passed because it
        keeps clear: never trapped, never replaced)."""
        cfg = self.cfg
        r_static = cfg.contact_static
        moving_clear = self._moving_clearance(pose, moving)
        # every rollout below is of (v, w) scaled by at most 1: returns beyond its reach (plus
        # the current clearance, for the first) cannot matter to any; the nearest serves the
        # clearance and whether resting here is free
        full, d2, static_clear = near
        clear0 = min(static_clear, moving_clear)
        path = abs(v) * self._steps * cfg.dt_s + max(0.0, clear0)
        reach = path + r_static
        # so too for tracked objects: none whose predicted centre stays beyond the command's
        # path and the contact distance can come near enough to any of its rollouts
        sure = path + cfg.contact_moving + _SURE_M
        keep = apart.min(axis=1) < sure * sure
        rollouts = _Rollouts(
            self,
            pose,
            v,
            w,
            full[d2 < reach * reach],
            moving[keep],
            (pred[0][keep], pred[1][keep]),
        )
        # the full command's, and (in the same batch, as cheap as one) the stop and slowdown
        # zones' scales, which the check against sitting ducks below asks for when they cut
        ttc1 = float(rollouts.ttcs(self._zone_scales)[0])
        eps = cfg.trap_epsilon
        # already within the static margin (a lidar that reads nearer than it), every rollout
        # touches at its first step: the command passes if it goes no deeper into that margin
        # and into no other. (A tracked walker within its margin is the evade stage's.)
        inside = static_clear < 0.0
        if inside:
            away = not rollouts.closer(static_clear - eps, min(moving_clear, 0.0) - eps)
        else:
            away = not math.isfinite(ttc1) and not rollouts.closer(clear0 - eps)
        if away:
            return Verdict(v, w, 1.0, "", ttc1, ""), True  # never trap: moving away passes
        if inside and v == 0.0:
            return Verdict(v, w, 1.0, "", ttc1, ""), False  # no speed to take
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
                if f == 0.0:
                    break  # nothing is more restrictive, and the first of equals wins
        f, kind, reason = best
        if not kind:
            return Verdict(v, w, 1.0, "", ttc1, ""), False
        # at rest every rollout sample is the pose itself: free iff no static return touches it
        resting_free = static_clear >= 0.0
        if f < 1.0 and resting_free and rollouts.ttcs([f])[0] < ttc1 + 0.5 * cfg.dt_s:
            # suppression would not delay the contact (something is heading into the robot):
            # take the scale that delays it most, preferring the faster on ties
            grid = np.linspace(1.0, 0.0, cfg.scales + 1)
            f = float(grid[int(np.argmax(rollouts.ttcs(grid)))])
            if f == 1.0:
                return Verdict(v, w, 1.0, "", ttc1, ""), False
            reason += f"; scale {f:.2f} delays it most"
        self.interventions += 1
        # when stopped, keep the rotation: turning in place does not change a circle's clearance
        return Verdict(f * v, w if f == 0.0 else f * w, f, kind, ttc1, reason), False

    def _evade(
        self,
        v: float,
        w: float,
        verdict: Verdict,
        pose: tuple[float, float, float],
        near: tuple[np.ndarray, np.ndarray, float],
        pred: tuple[np.ndarray, np.ndarray],
        apart: np.ndarray,
        twist: tuple[float, float],
    ) -> Verdict | None:
        """Stage 6: the lattice command that keeps farthest from contact (of the tracked
        objects' :meth:`_predicted` centres ``pred``, ``apart`` from the pose as
        :meth:`_suppress` has them), when the filtered command (and, with
        ``evade.resting_hit``, stopping too) is predicted into contact within ``evade.time_s``;
        None to keep the verdict."""
        cfg, ev = self.cfg, self.cfg.evade
        if ev.resting_hit and self._stopping_clear(twist, near, apart):
            return None  # most calls end here, before any rollout
        near_pts = self._within_reach(near)
        cands = self._cands.copy()
        cands[0] = verdict.v, verdict.w
        soon_k, kh = self._evade_soon, self._evade_steps
        xs, ys = self._ramp(pose, twist, cands, max(soon_k, kh))
        first = [0, len(cands) - 1]  # the filtered command and stopping
        # each check asks only about the tracked objects its rollouts can reach: a centre
        # that stays farther from the pose than they drive, plus the distance that counts
        # (until the trigger time, contact with the margins; over the lattice's horizon,
        # ``enough_m`` from touching), is nowhere nearer than that to any of their samples
        nearest = np.sqrt(apart.min(axis=1))
        drive = max(self._evade_speed, abs(twist[0])) * cfg.dt_s
        ds, dm = self._distances(
            xs[first, :soon_k],
            ys[first, :soon_k],
            near_pts,
            pred,
            nearest < drive * soon_k + cfg.contact_moving + _SURE_M,
        )
        hits = self._margin_clearance(ds, dm) < 0.0
        soon = np.asarray(hits.any(axis=1))
        if not soon[0] or (ev.resting_hit and not soon[1]):
            return None
        hit = hits[0]
        cands = cands[:-1]  # the filtered command, then the lattice
        true = self._lattice_clearance(
            *self._distances(
                xs[:-1, :kh],
                ys[:-1, :kh],
                near_pts,
                pred,
                nearest < drive * kh + cfg.contact_walker + ev.enough_m + _SURE_M,
            )
        )
        # (beyond ``enough_m`` the pruned objects' distances are not known: all clear alike)
        true = np.minimum(true, ev.enough_m)
        score = np.round(true / ev.resolution_m)
        off = self._offset(cands[:, 0], cands[:, 1], v, w)
        best = int(np.lexsort((off, -score))[0])
        if best == 0 or score[best] <= score[0]:
            return None
        ev_v, ev_w = (float(c) for c in cands[best])
        return Verdict(
            ev_v,
            ev_w,
            0.0,
            "evade",
            verdict.ttc,
            f"evade: contact predicted in {(np.argmax(hit) + 1) * cfg.dt_s:.2f} s; "
            f"({ev_v:.2f}, {ev_w:.2f}) keeps {true[best]:.2f} m clear (scored; at most "
            f"{ev.enough_m:.2f})",
        )

    def _stopping_clear(
        self,
        twist: tuple[float, float],
        near: tuple[np.ndarray, np.ndarray, float],
        apart: np.ndarray,
    ) -> bool:
        """Whether stopping from ``twist`` surely keeps clear of contact until the evade
        stage's trigger time, without a rollout: braking at the robot's limit, the robot's
        centre stays within the distance L it brakes over of ``pose``, so nothing whose
        distance to contact (the static returns' from ``near``, each tracked object's predicted
        centre's from its squared distances to the pose ``apart`` float[m, steps]) stays above
        L can be touched. True only where the stopping rollout would find no contact either."""
        brake = abs(twist[0]) - self._braked
        reach = float(brake[brake > 0.0].sum()) * self.cfg.dt_s + _SURE_M
        if near[2] <= reach:
            return False
        soon = apart[:, : self._evade_soon]
        if not soon.size:
            return True
        near_sq = float(soon.min())
        sure = self.cfg.contact_moving + reach
        return near_sq > sure * sure

    def _offset(self, cv: Any, cw: Any, v: float, w: float) -> Any:
        """How far the command(s) (cv, cw) lie from the one asked for, (v, w): |dv| / v_max +
        |dw| / w_max (scalars or arrays alike)."""
        rb = self.robot
        return np.abs(cv - v) / rb.v_max + np.abs(cw - w) / rb.w_max

    def _lattice_clearance(self, ds: np.ndarray, dm: np.ndarray) -> np.ndarray:
        """float[c]: the clearance [m] (no margins) each of c commands keeps over the lattice's
        horizon, from the centre distances float[c, k] of :meth:`_distances`; a distance to a
        tracked object t seconds ahead counts ``evade.discount_mps`` x t larger."""
        cfg = self.cfg
        walker = dm - cfg.contact_walker + cfg.evade.discount_mps * self._times[: ds.shape[1]]
        return np.minimum(ds - cfg.radius, walker).min(axis=1)

    def _margin_clearance(self, ds: np.ndarray, dm: np.ndarray) -> np.ndarray:
        """Distance to contact with the margins [m] from the centre distances of
        :meth:`_distances`."""
        cfg = self.cfg
        return np.minimum(ds - cfg.contact_static, dm - cfg.contact_moving)

    def _within_reach(self, near: tuple[np.ndarray, np.ndarray, float]) -> np.ndarray:
        """The static returns any lattice rollout can come within ``evade.enough_m`` of
        contact with (float[n, 2]), of the :meth:`_static_clearance` ``near``."""
        cfg, rb = self.cfg, self.robot
        pts, d2, _ = near
        reach = max(rb.v_max, -rb.v_min) * self._steps * cfg.dt_s
        reach += cfg.radius + max(cfg.static_margin, cfg.evade.enough_m)
        return pts[d2 < reach * reach]

    def _predicted(self, moving: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The tracked objects' (float[m, 4]) predicted centres x, y float[m, 1, steps] at
        each rollout step's time, at constant velocity (objects first: numpy reduces across
        rows far faster than along short ones)."""
        m = moving[:, :, None, None]
        return m[:, 0] + m[:, 2] * self._times, m[:, 1] + m[:, 3] * self._times

    def _distances(
        self,
        xs: np.ndarray,
        ys: np.ndarray,
        static: np.ndarray,
        pred: tuple[np.ndarray, np.ndarray],
        objects: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """(The distance [m] from the robot's centre to the nearest of ``static`` float[n, 2],
        and to the nearest tracked object's :meth:`_predicted` centre ``pred`` (of those
        ``objects`` selects, bool[m]; all without it)) float[c, k] each, at the positions
        float[c, k] of the first k steps of c rollouts (:meth:`_ramp`); inf where none."""
        if objects is not None:
            pred = pred[0][objects], pred[1][objects]
        ds = np.full(xs.shape, np.inf)
        if len(static):  # among clutter some ten times faster than the pairs' differences
            p = np.empty((xs.size, 2))
            p[:, 0], p[:, 1] = xs.ravel(), ys.ravel()
            ds = np.sqrt(nearest_sq(p, static)).reshape(xs.shape)
        k = xs.shape[1]
        if not len(pred[0]):
            return ds, np.full(xs.shape, np.inf)
        dx, dy = pred[0][..., :k] - xs, pred[1][..., :k] - ys  # [objects, c, k]
        return ds, np.sqrt((dx * dx + dy * dy).min(axis=0))

    def _ramp(
        self,
        pose: tuple[float, float, float],
        twist: tuple[float, float],
        cands: np.ndarray,
        steps: int | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Positions float[c, steps] of the robot driving each of ``cands`` float[c, 2] from
        ``pose`` at ``twist`` (the first ``steps`` of the rollout, all without it), as the
        simulator steps it: the command held within the robot's limits, the twist moving toward
        it by at most an acceleration step per rollout step (after k steps v0 + clip(v - v0,
        -k dv, k dv)), each step the exact arc of its twist."""
        lo, hi = self._limits
        reach = self._twist_reach[..., :steps]
        now = np.array(twist, np.float64)[:, None, None] * self.cfg.dt_s
        # each step's length [m] and turn [rad], (v dt, w dt) float[2, c, steps]
        step = np.minimum(np.maximum(cands.T[..., None] * self.cfg.dt_s, lo), hi) - now
        v, w = now + np.minimum(np.maximum(step, -reach), reach)
        half = 0.5 * w
        mid = (pose[2] + w.cumsum(axis=1)) - half  # heading halfway through each step
        # the chord of each step's arc, (2 v / w) sin(w dt / 2), as v dt where w = 0
        np.copyto(half, 1e-20, where=half == 0.0)
        chord = v * (np.sin(half) / half)
        return (
            pose[0] + (chord * np.cos(mid)).cumsum(axis=1),
            pose[1] + (chord * np.sin(mid)).cumsum(axis=1),
        )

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
        twist: tuple[float, float] = (0.0, 0.0),
    ) -> Verdict:
        """One command through the whole filter: staleness, tracking, zones, evasion from the
        odometry's ``twist``. Time not advancing (a new episode, a replay) starts afresh:
        no tracks, no interventions."""
        self._restart_before(cmd_stamp)
        observed = None
        fresh = not self.stale(cmd_stamp, scan_stamp, odom_stamp)
        if fresh and ranges is not None and pose is not None and scan_stamp is not None:
            observed = self.observe(ranges, angles, pose, scan_stamp)
        return self.decide(v, w, cmd_stamp, pose, observed, scan_stamp, odom_stamp, twist)

    def _restart_before(self, stamp: float) -> None:
        """Time not advancing (a new episode, a replay; a graph's episode start hands over its
        first tick at the stamp of the sim's own start): no tracks, no scans, no
        interventions."""
        last = self.tracker.stamp
        if last is not None and stamp <= last:
            self.reset()

    def prepare(
        self, ranges: np.ndarray, angles: np.ndarray, pose: tuple[float, float, float], stamp: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """The scan's half of :meth:`step`, done as soon as scan and odometry are in (before
        the command): :meth:`observe`, starting afresh when time does not advance."""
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
        twist: tuple[float, float] = (0.0, 0.0),
    ) -> Verdict:
        """The command's half: staleness (or nothing observed yet: stop), then zones and
        evasion (from the odometry's ``twist``) against what :meth:`prepare` returned.
        ``prepare`` then ``decide`` gives :meth:`step`'s verdict whenever the inputs are
        fresh."""
        why = self.stale(cmd_stamp, scan_stamp, odom_stamp)
        if why or observed is None or pose is None:
            self.interventions += 1
            return Verdict(0.0, 0.0, 0.0, "stale", -1.0, why or "missing input")
        return self.filter(v, w, pose, *observed, twist)


class _Rollouts:
    """One command's rollouts by speed scale s in [0, 1]. (s v, s w) drives the same arc s
    times slower, so the times at which the arc passes within contact distance of a static
    return are found once per command (:func:`contact_intervals`), and a scale only asks which
    of its samples fall among them; tracked objects move with time and are tested at each
    scale's samples. Each scale is rolled out once: the zones, the approach search's two grids
    and the no-sitting-duck check ask for overlapping scales (0, 1/2, k/8 are all on the
    coarse grid)."""

    def __init__(
        self,
        flt: SafetyFilter,
        pose: tuple[float, float, float],
        v: float,
        w: float,
        static: np.ndarray,
        moving: np.ndarray,
        pred: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        """``pred``: the tracked objects' :meth:`SafetyFilter._predicted` centres, when the
        caller has them already."""
        cfg = flt.cfg
        self.pose, self.v, self.w = pose, v, w
        self.steps, self.dt = flt._steps, cfg.dt_s
        self.times, self._predict = flt._times, flt._predicted
        self.static = np.asarray(static, np.float64).reshape(-1, 2)
        self.moving = np.asarray(moving, np.float64).reshape(-1, 4)
        self.r_static = cfg.contact_static
        self.r_moving = cfg.contact_moving
        self.intervals = self._intervals(self.r_static)
        self._known: dict[float, float] = {}
        #: the tracked objects' predicted centres x, y float[objects, 1, steps], once needed
        self._pred = pred
        #: the full command's :meth:`_moving_d2` float[1, steps], once computed
        self._full_d2: np.ndarray | None = None

    def _intervals(self, radius: float) -> tuple[np.ndarray, np.ndarray]:
        return contact_intervals(
            self.pose, self.v, self.w, self.static, radius, self.steps * self.dt
        )

    def _moving_d2(self, scales: np.ndarray) -> np.ndarray:
        """float[len(scales), steps]: the squared distance [m^2] from each scale's rollout
        sample to the nearest tracked object's predicted centre (objects move with time, not
        with the scale)."""
        if self._pred is None:
            self._pred = self._predict(self.moving)
        xs, ys = arc_points(*self.pose, self.v, self.w, scales[:, None] * self.times)
        dx, dy = self._pred[0] - xs, self._pred[1] - ys  # [objects, scales, steps]
        return (dx * dx + dy * dy).min(axis=0)

    def _first(
        self,
        scales: np.ndarray,
        intervals: tuple[np.ndarray, np.ndarray],
        r_moving: float,
        d2: np.ndarray | None = None,
    ) -> np.ndarray:
        """The first step (1-based; steps + 1 if none) of each scale's rollout within the
        static ``intervals`` or within ``r_moving`` of a tracked object's predicted centre
        (``d2``: the scales' :meth:`_moving_d2`, when known)."""
        k = first_steps(intervals, scales, self.steps, self.dt)
        if len(self.moving) and r_moving > 0.0:
            touch = (self._moving_d2(scales) if d2 is None else d2) < r_moving * r_moving
            k = np.minimum(k, np.where(touch.any(axis=1), touch.argmax(axis=1) + 1, k))
        return k

    def ttcs(self, scales: np.ndarray | list[float]) -> np.ndarray:
        """Time to contact [s] (inf if none) of each of ``scales``."""
        want = [float(s) for s in scales]
        new = list(dict.fromkeys(s for s in want if s not in self._known))
        if new:
            sc = np.array(new)
            d2 = self._moving_d2(sc) if len(self.moving) else None
            if d2 is not None and 1.0 in new:  # kept for closer()
                self._full_d2 = d2[new.index(1.0)][None]
            k = self._first(sc, self.intervals, self.r_moving, d2)
            got = np.where(k <= self.steps, self.dt * k, math.inf)
            self._known.update(zip(new, got.tolist(), strict=True))
        return np.array([self._known[s] for s in want])

    def closer(self, margin: float, moving_margin: float | None = None) -> bool:
        """Whether the full command's rollout ever comes nearer than ``margin`` [m] (the
        current clearance, less the trap epsilon) to contact with anything; with
        ``moving_margin``, ``margin`` is the static returns' and that the tracked objects'."""
        if not math.isfinite(margin):
            return False  # nothing in sight at all
        mm = margin if moving_margin is None else moving_margin
        iv = self._intervals(self.r_static + margin)
        k = self._first(np.ones(1), iv, self.r_moving + mm, self._full_d2)
        return bool(k[0] <= self.steps)

    def largest_ok(self, t_min: float, grid: np.ndarray, default: float) -> float:
        """The largest of ``grid``'s scales with ttc >= t_min (``default`` if none)."""
        ok = self.ttcs(grid) >= t_min
        return float(grid[np.flatnonzero(ok)[-1]]) if ok.any() else default
