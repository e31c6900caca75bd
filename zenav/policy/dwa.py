"""Dynamic window approach (Fox, Burgard & Thrun 1997) over the lidar scan: the classical
motion-policy baseline. Named after the algorithm's steps (as in PythonRobotics' DWA):
``calc_dynamic_window``, ``predict_trajectory`` (inside the numba scorer,
:mod:`zenav.policy.dwa_score`), ``calc_control``.

All geometry in the robot frame: x forward, y left [m]; the sub-goal as (x, y).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from zenav.sim.robot import RobotProfile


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
    otherwise often freezes in front of obstacles."""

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


def calc_dynamic_window(
    v: float, w: float, rb: RobotProfile, cfg: DWAConfig
) -> tuple[float, float, float, float]:
    """(v_lo, v_hi, w_lo, w_hi): the speeds reachable within window_dt, inside the limits."""
    dv, dw = rb.a_max * cfg.window_dt, rb.alpha_max * cfg.window_dt
    return max(0.0, v - dv), min(rb.v_max, v + dv), max(-rb.w_max, w - dw), min(rb.w_max, w + dw)


class DWA:
    """DWA motion policy: ``calc_control(ranges, angles, v, w, subgoal_xy) -> (v, w)``."""

    def __init__(self, cfg: DWAConfig, robot: RobotProfile) -> None:
        # the numba scorer is imported here, not with the module: a process running a learned
        # policy reads DWAConfig from the low-level config and need not compile or load it
        from zenav.policy.dwa_score import score

        self.cfg = cfg
        self.robot = robot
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
