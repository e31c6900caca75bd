"""Low-level controller core: (perception, odometry, sub-goal) -> (v, w), with a pluggable
motion policy chosen by name. Shared by the lowlevel service and in-process evaluation."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from zenav.config import ROOT, load
from zenav.perception.core import PerceptionConfig
from zenav.policy.dwa import DWA, DWAConfig
from zenav.sim.robot import RobotProfile, load_robot


@dataclass(frozen=True)
class LowLevelConfig:
    """policy: motion policy ("dwa"; "cpo" / "ppo" once trained). robot: profile whose limits
    bound the commands. dwa: DWA parameters."""

    policy: str = "dwa"
    robot: str = "sim"
    dwa: DWAConfig = field(default_factory=DWAConfig)


def load_lowlevel_config(path: str = "config/lowlevel.yaml") -> LowLevelConfig:
    return load(LowLevelConfig, ROOT / path)


@dataclass(frozen=True)
class LowLevelObs:
    """One control tick: policy-geometry ranges float32[n] [m], pooled float32[36] [m],
    obstacles float32[k, 2] (d, theta), odometry twist (v [m/s], w [rad/s]), sub-goal in the
    robot frame (x, y) [m]."""

    ranges: np.ndarray
    pooled: np.ndarray
    points: np.ndarray
    v: float
    w: float
    subgoal: tuple[float, float]


class MotionPolicy(Protocol):
    def act(self, obs: LowLevelObs) -> tuple[float, float]: ...
    def reset(self) -> None: ...


class DWAPolicy:
    def __init__(self, cfg: LowLevelConfig, pcfg: PerceptionConfig, robot: RobotProfile) -> None:
        self.dwa = DWA(cfg.dwa, robot)
        self.angles = pcfg.angles()

    def reset(self) -> None:
        pass

    def act(self, obs: LowLevelObs) -> tuple[float, float]:
        return self.dwa.calc_control(obs.ranges, self.angles, obs.v, obs.w, obs.subgoal)


def make_motion_policy(
    cfg: LowLevelConfig, pcfg: PerceptionConfig, robot: RobotProfile | None = None
) -> MotionPolicy:
    robot = robot or load_robot(cfg.robot)
    if cfg.policy == "dwa":
        return DWAPolicy(cfg, pcfg, robot)
    raise ValueError(f"unknown motion policy {cfg.policy!r} (available: dwa)")


def subgoal_in_robot_frame(
    pose: tuple[float, float, float], x: float, y: float
) -> tuple[float, float]:
    """Odom-frame point -> robot frame (x forward, y left)."""
    dx, dy = x - pose[0], y - pose[1]
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return c * dx + s * dy, -s * dx + c * dy
