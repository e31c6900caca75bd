"""Dynamic window approach (Fox, Burgard & Thrun 1997) over the lidar scan: the classical
motion-policy baseline. Named after the algorithm's steps (as in PythonRobotics' DWA):
``calc_dynamic_window``, ``predict_trajectory`` (inside the numba scorer,
:mod:`zenav.policy.dwa_score`, or its numpy twin :func:`score_numpy`), ``calc_control``.

All geometry in the robot frame: x forward, y left [m]; the sub-goal as (x, y).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from zenav.sim.robot import RobotProfile


@dataclass(frozen=True)
class DetourConfig:
    """When DWA has brought the goal no nearer by ``progress_m`` [m] for ``window_s`` [s], it
    steers for a detour goal: the goal turned by ``angle`` [rad] toward the side with more room,
    until a lane of the robot's width plus ``margin_m`` [m] toward the goal is free for
    ``clear_m`` [m] (or up to the goal), or for ``max_s`` [s] at most. enabled: off, the plain
    DWA."""

    enabled: bool = True
    window_s: float = 6.0
    progress_m: float = 0.3
    angle: float = 1.5708
    clear_m: float = 1.5
    margin_m: float = 0.07
    max_s: float = 8.0

    def validate(self) -> None:
        if self.window_s <= 0 or self.max_s <= 0 or self.progress_m <= 0 or self.clear_m <= 0:
            raise ValueError("window_s, max_s, progress_m and clear_m must be positive")
        if not 0.0 < self.angle < math.pi:
            raise ValueError(f"angle must lie in (0, pi) rad, not {self.angle}")


@dataclass(frozen=True)
class DWAConfig:
    """v_samples, w_samples: grid over the dynamic window. horizon_s: prediction time [s];
    predict_dt: prediction step [s]. window_dt: the window spans what the robot can reach in
    this time [s] (its acceleration limits). Cost of a trajectory = heading_weight x (heading
    error at its end / pi) + goal_weight x (change of goal distance / the horizon's reach)
    + clearance_weight x max(0, 1 - clearance / clearance_cap) - speed_weight x v / v_max.
    safety_margin: extra clearance a trajectory must keep [m]. point_stride: use every k-th
    beam. stuck_turn_speed: yaw rate when no trajectory is admissible [rad/s]. stall_speed: when
    the best trajectory would leave the robot standing short of its goal (slower than this
    [m/s]), the best admissible trajectory at least this fast is taken instead: DWA's cost
    otherwise often freezes in front of obstacles. detour: leaving a local minimum
    (:class:`Detour`)."""

    v_samples: int = 9
    w_samples: int = 21
    horizon_s: float = 2.0
    predict_dt: float = 0.1
    window_dt: float = 0.3
    heading_weight: float = 0.3
    goal_weight: float = 1.0
    clearance_weight: float = 0.5
    speed_weight: float = 0.2
    safety_margin: float = 0.07
    clearance_cap: float = 0.6
    point_stride: int = 2
    stuck_turn_speed: float = 1.0
    stall_speed: float = 0.05
    detour: DetourConfig = field(default_factory=DetourConfig)


def calc_dynamic_window(
    v: float, w: float, rb: RobotProfile, cfg: DWAConfig
) -> tuple[float, float, float, float]:
    """(v_lo, v_hi, w_lo, w_hi): the speeds reachable within window_dt, inside the limits."""
    dv, dw = rb.a_max * cfg.window_dt, rb.alpha_max * cfg.window_dt
    return max(0.0, v - dv), min(rb.v_max, v + dv), max(-rb.w_max, w - dw), min(rb.w_max, w + dw)


def score_numpy(
    vs: np.ndarray,
    ws: np.ndarray,
    v0: float,
    w0: float,
    amax: float,
    alphamax: float,
    pts: np.ndarray,
    gx: float,
    gy: float,
    steps: int,
    dt: float,
    radius: float,
    margin: float,
    cap: float,
    vmax: float,
    wh: float,
    wg: float,
    wc: float,
    wv: float,
) -> tuple[float, float, bool]:
    """The numba scorer (:func:`zenav.policy.dwa_score.score`) in numpy, for a process that
    must not load numba (with LLVM and scipy about 130 MB): the same rollouts (the twist
    ramping from (v0, w0) toward each sample within the acceleration limits, Euler steps), the
    same clearance, cost and first-of-equals choice, to floating point (every rollout in one
    pass, with no early exit: about twice the compiled loops' time, 2.5 ms against 1.2 on
    random windows of a few hundred points)."""
    v, w = (a.ravel() for a in np.meshgrid(vs, ws, indexing="ij"))  # v-major, as the loops
    if not len(v):
        return 0.0, 0.0, False
    k = np.arange(1, steps + 1) * dt
    # after k steps the twist has moved toward the sample by at most k acceleration steps
    cv = v0 + np.clip((v - v0)[:, None], -amax * k, amax * k)
    cw = w0 + np.clip((w - w0)[:, None], -alphamax * k, alphamax * k)
    th = np.cumsum(cw * dt, axis=1)
    before = np.concatenate([np.zeros((len(v), 1)), th[:, :-1]], axis=1)  # heading at the step
    x = np.cumsum(cv * np.cos(before) * dt, axis=1)
    y = np.cumsum(cv * np.sin(before) * dt, axis=1)
    if len(pts):
        from zenav.safety.core import nearest_sq

        p = np.stack([x.ravel(), y.ravel()], axis=1)
        d = np.sqrt(nearest_sq(p, np.asarray(pts, np.float64))).reshape(x.shape) - radius
        clear = d.min(axis=1)
    else:
        clear = np.full(len(v), np.inf)
    ok = clear >= margin
    if not ok.any():
        return 0.0, 0.0, False
    ex, ey = gx - x[:, -1], gy - y[:, -1]
    head = np.abs((np.arctan2(ey, ex) - th[:, -1] + math.pi) % (2 * math.pi) - math.pi) / math.pi
    goal = (np.hypot(ex, ey) - math.hypot(gx, gy)) / (vmax * steps * dt)
    near = np.maximum(0.0, 1.0 - clear / cap)
    cost = np.where(ok, wh * head + wg * goal + wc * near - wv * v / vmax, np.inf)
    best = int(np.argmin(cost))
    return float(v[best]), float(w[best]), True


class DWA:
    """DWA motion policy: ``calc_control(ranges, angles, v, w, subgoal_xy) -> (v, w)``.
    ``compiled``: score with the numba loops (:mod:`zenav.policy.dwa_score`); False: with
    :func:`score_numpy`, never loading numba."""

    def __init__(self, cfg: DWAConfig, robot: RobotProfile, compiled: bool = True) -> None:
        self.cfg = cfg
        self.robot = robot
        self._score: Callable[..., tuple[float, float, bool]] = score_numpy
        if compiled:
            # imported here, not with the module: a process running a learned policy reads
            # DWAConfig from the low-level config and need not compile or load it
            from zenav.policy.dwa_score import score

            self._score = score

    def calc_control(
        self, ranges: np.ndarray, angles: np.ndarray, v: float, w: float, goal: tuple[float, float]
    ) -> tuple[float, float]:
        cfg, rb = self.cfg, self.robot
        r = np.asarray(ranges, np.float64)[:: cfg.point_stride]
        a = np.asarray(angles, np.float64)[:: cfg.point_stride]
        ok = np.isfinite(r)
        pts = np.stack([r[ok] * np.cos(a[ok]), r[ok] * np.sin(a[ok])], axis=1).reshape(-1, 2)
        v_lo, v_hi, w_lo, w_hi = calc_dynamic_window(v, w, rb, cfg)
        # points beyond the farthest reach plus the clearance cap cannot change any score
        # (clearance enters only as min(clearance, cap)): drop them, exactly
        reach = max(v_hi, abs(v)) * cfg.horizon_s + rb.radius + cfg.clearance_cap
        pts = pts[np.hypot(pts[:, 0], pts[:, 1]) < reach]
        vs = np.linspace(v_lo, v_hi, cfg.v_samples)
        ws = np.linspace(w_lo, w_hi, cfg.w_samples)
        steps = max(1, int(round(cfg.horizon_s / cfg.predict_dt)))
        args = (
            v,
            w,
            rb.a_max,
            rb.alpha_max,
            pts,
            goal[0],
            goal[1],
            steps,
            cfg.predict_dt,
            rb.radius,
            cfg.safety_margin,
            cfg.clearance_cap,
            rb.v_max,
            cfg.heading_weight,
            cfg.goal_weight,
            cfg.clearance_weight,
            cfg.speed_weight,
        )
        bv, bw, found = self._score(vs, ws, *args)
        if (
            found
            and bv < cfg.stall_speed
            and abs(v) < cfg.stall_speed
            and math.hypot(*goal) > cfg.stall_speed * cfg.horizon_s
        ):
            # stalled short of the goal: take the best trajectory that keeps moving, if any
            moving = vs[vs >= cfg.stall_speed]
            if len(moving):
                mv, mw, moved = self._score(moving, ws, *args)
                if moved:
                    bv, bw = mv, mw
        if not found:  # nothing admissible: stop and turn toward the goal
            return 0.0, math.copysign(cfg.stuck_turn_speed, math.atan2(goal[1], goal[0]) or 1.0)
        return float(bv), float(bw)


def subgoal_in_odom(
    pose: tuple[float, float, float], subgoal: tuple[float, float]
) -> tuple[float, float]:
    """A robot-frame sub-goal (x forward, y left) seen from the odom ``pose`` -> odom frame."""
    x, y, yaw = pose
    sx, sy = subgoal
    c, s = math.cos(yaw), math.sin(yaw)
    return x + c * sx - s * sy, y + s * sx + c * sy


class ProgressClock:
    """How long the robot has brought its goal no nearer by ``progress_m`` [m]: the clock that
    DWA's detour, the learned policy's progress watchdog and the crowd model's patience each
    keep. ``update(goal, d, t)`` takes the tick's goal in the odom frame, its distance ``d``
    [m] and the stamp ``t`` [s]; a goal more than ``new_goal_m`` [m] from the one the count
    holds starts it afresh (and ``update`` returns True), as does coming ``progress_m`` nearer
    than the best since it began (``follow_goal``: which then holds the tick's goal too).
    ``idle(t)``: the seconds since; ``restart(d, t, goal)``: a fresh count from there."""

    def __init__(self, progress_m: float, new_goal_m: float, follow_goal: bool = False) -> None:
        self.progress_m = progress_m
        self.new_goal_m = new_goal_m
        self.follow_goal = follow_goal
        self.reset()

    def reset(self) -> None:
        self.goal: tuple[float, float] | None = None
        self.best = math.inf  # the nearest the goal came since the count began [m]
        self.since = 0.0  # when the count began [s]

    def update(self, goal: tuple[float, float], d: float, t: float) -> bool:
        if self.goal is None or math.dist(goal, self.goal) > self.new_goal_m:
            self.goal, self.best, self.since = goal, d, t
            return True
        if d < self.best - self.progress_m:
            self.best, self.since = d, t
            if self.follow_goal:
                self.goal = goal
        return False

    def restart(self, d: float, t: float, goal: tuple[float, float] | None = None) -> None:
        self.best, self.since = d, t
        if goal is not None:
            self.goal = goal

    def idle(self, t: float) -> float:
        return t - self.since


class Detour:
    """Out of DWA's local minimum, a goal straight behind an obstacle that fills the window
    (Fox et al. name it: DWA alone has no memory of where it has been). DWA's cost there holds
    the robot still facing the obstacle, each turning trajectory costing more heading than it
    gains in speed. Like the boundary-following phase of a bug algorithm (Lumelsky & Stepanov),
    the robot then goes round: DWA steers for the goal turned toward the freer side, so the goal
    stays abeam while the obstacle passes, and takes the goal back once the lane toward it is
    free. The goal distance and its progress come from the odometry pose, so a sub-goal that moves
    in the world (by more than progress_m) starts afresh. ``goal(pose, stamp, subgoal, ranges, angles) -> subgoal`` to steer
    for (the robot frame)."""

    def __init__(self, cfg: DetourConfig, radius: float) -> None:
        self.cfg = cfg
        self.radius = radius
        self.reset()

    def reset(self) -> None:
        #: since the goal (odom frame; one that moves by progress_m is another) last came
        #: progress_m nearer
        self.clock = ProgressClock(self.cfg.progress_m, self.cfg.progress_m)
        self._fresh()

    def _fresh(self) -> None:
        self.side = 0.0  # +1: round by the left, -1: by the right, 0: no detour
        self.started = 0.0
        self.count = 0

    def _free(self, pts: np.ndarray, bearing: float, length: float) -> bool:
        """No return in the lane of the robot's width plus the margin toward ``bearing``."""
        c, s = math.cos(bearing), math.sin(bearing)
        along = pts[:, 0] * c + pts[:, 1] * s
        across = -pts[:, 0] * s + pts[:, 1] * c
        hit = (along > 0.0) & (along < length) & (np.abs(across) < self.radius + self.cfg.margin_m)
        return not bool(hit.any())

    def goal(
        self,
        pose: tuple[float, float, float],
        stamp: float,
        subgoal: tuple[float, float],
        ranges: np.ndarray,
        angles: np.ndarray,
    ) -> tuple[float, float]:
        c = self.cfg
        if not c.enabled:
            return subgoal
        d = math.hypot(*subgoal)
        if self.clock.update(subgoal_in_odom(pose, subgoal), d, stamp):
            self._fresh()  # another goal: no detour, none counted
        if not self.side and self.clock.idle(stamp) < c.window_s:
            return subgoal
        r = np.asarray(ranges, np.float64)
        a = np.asarray(angles, np.float64)
        ok = np.isfinite(r)
        pts = np.stack([r[ok] * np.cos(a[ok]), r[ok] * np.sin(a[ok])], axis=1).reshape(-1, 2)
        bearing = math.atan2(subgoal[1], subgoal[0])
        if self.side:
            if stamp - self.started >= c.max_s or self._free(pts, bearing, min(d, c.clear_m)):
                self.side = 0.0  # round it (or long enough): the goal again, a fresh window
                self.clock.restart(d, stamp)
                return subgoal
        else:
            # the side of the goal's bearing with more room within clear_m (no return: all of
            # it; an unknown beam, NaN, read nearer than the lidar's minimum: none)
            rel = np.angle(np.exp(1j * (a - bearing)))
            room = np.minimum(np.where(np.isnan(r), 0.0, r), c.clear_m)
            left = room[(rel > 0) & (rel < math.pi)].mean() if (rel > 0).any() else 0.0
            right = room[(rel < 0) & (rel > -math.pi)].mean() if (rel < 0).any() else 0.0
            self.side = 1.0 if left >= right else -1.0
            self.started = stamp
            self.count += 1
        turn = bearing + self.side * c.angle
        return d * math.cos(turn), d * math.sin(turn)
