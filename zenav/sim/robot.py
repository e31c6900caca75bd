"""Differential-drive robot: limits and circular footprint (pure data: the kinematics both
backends use are in :mod:`zenav.sim.motion`, so a process that only reads a profile does not
load numba)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from zenav.config import ROOT, load
from zenav.msg import Scan

ROBOT_DIR = ROOT / "config" / "robots"


@dataclass(frozen=True)
class RobotProfile:
    """Limits and footprint of a differential-drive robot.

    radius: circular footprint radius [m].
    v_min, v_max: forward speed limits [m/s] (v_min < 0 allows reversing).
    w_max: yaw-rate limit [rad/s] (symmetric).
    a_max: linear acceleration limit [m/s^2]; alpha_max: yaw acceleration limit [rad/s^2].
    lidar_*: the robot's own lidar (the sim renders this geometry).
    """

    name: str
    radius: float
    v_min: float
    v_max: float
    w_max: float
    a_max: float
    alpha_max: float
    lidar_beams: int = 1080
    lidar_range_min: float = 0.3
    lidar_range_max: float = 6.0
    lidar_angle_min: float = -math.pi
    description: str = ""

    def validate(self) -> None:
        if self.radius <= 0 or self.v_max <= 0 or self.w_max <= 0:
            raise ValueError("radius, v_max and w_max must be positive")
        if self.v_min > 0 or self.a_max <= 0 or self.alpha_max <= 0:
            raise ValueError("need v_min <= 0 and positive acceleration limits")
        if self.lidar_beams < 1 or self.lidar_range_max <= self.lidar_range_min:
            raise ValueError("need lidar_beams >= 1 and lidar_range_max > lidar_range_min")

    @property
    def lidar_increment(self) -> float:
        """Angle between beams [rad] for a full 360 deg scan."""
        return 2 * math.pi / self.lidar_beams

    def scan_message(self, ranges: np.ndarray, stamp: float, seq: int) -> Scan:
        """The ``Scan`` message of this robot's lidar for ``ranges`` float32[lidar_beams]."""
        return Scan(
            ranges=ranges,
            angle_min=self.lidar_angle_min,
            angle_increment=self.lidar_increment,
            range_min=self.lidar_range_min,
            range_max=self.lidar_range_max,
            stamp=stamp,
            seq=seq,
        )

    def clamp(self, v: float, w: float) -> tuple[float, float]:
        """The command (v [m/s], w [rad/s]) within the velocity limits, curvature kept (v and w
        scaled by one factor, so the robot drives the same arc slower); a non-finite command
        becomes a stop."""
        if not (math.isfinite(v) and math.isfinite(w)):
            return 0.0, 0.0
        v_lim = self.v_max if v > 0 else -self.v_min
        k = min(
            1.0,
            v_lim / abs(v) if v and v_lim > 0 else (0.0 if v else 1.0),
            self.w_max / abs(w) if w else 1.0,
        )
        return v * k, w * k

    def beam_angles(self) -> np.ndarray:
        """float64[n] beam bearings in the robot frame [rad]."""
        return self.lidar_angle_min + np.arange(self.lidar_beams) * self.lidar_increment


def load_robot(name: str) -> RobotProfile:
    """A robot profile from ``config/robots/<name>.yaml``."""
    return load(RobotProfile, ROBOT_DIR / f"{name}.yaml")
