"""Low-level controller core: (perception, odometry, sub-goal) -> (v, w), with a pluggable
motion policy chosen by name. Shared by the lowlevel service and in-process evaluation."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Protocol, TypeVar

import numpy as np

from zenav.config import ROOT, load, project_path
from zenav.errors import ConfigError
from zenav.perception.core import PerceptionConfig, padded_obstacles
from zenav.policy.dwa import DWA, DWAConfig
from zenav.policy.features import FeatureHistory, FeatureSpec, frame_features, to_command
from zenav.policy.recovery import Recovery, RecoveryConfig
from zenav.sim.robot import RobotProfile, load_robot


@dataclass(frozen=True)
class LowLevelConfig:
    """policy: motion policy ("dwa", "cpo" or "ppo"). robot: profile whose limits bound the
    commands. dwa: DWA parameters. models: model file of each learned policy. hidden,
    history, v_min: what the learned policies were trained with (checked against the model's
    metadata on load). threads: torch threads for inference. recovery: what the learned
    policies do when pinned against an obstacle (zenav/policy/recovery.py)."""

    policy: str = "dwa"
    robot: str = "sim"
    dwa: DWAConfig = field(default_factory=DWAConfig)
    models: dict[str, str] = field(
        default_factory=lambda: {"cpo": "models/lowlevel_cpo.pt", "ppo": "models/lowlevel_ppo.pt"}
    )
    hidden: list[int] = field(default_factory=lambda: [256, 256])
    history: int = 4
    v_min: float = 0.0
    threads: int = 1
    recovery: RecoveryConfig = field(default_factory=RecoveryConfig)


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


class LearnedPolicy:
    """A trained actor (CPO or PPO) behind the paper's observation, with its own frame history
    (reset on every new goal). Deterministic: the Gaussian's mean."""

    def __init__(self, cfg: LowLevelConfig, pcfg: PerceptionConfig, robot: RobotProfile) -> None:
        import torch

        from zenav.policy.nets import NumpyMLP, load_actor

        torch.set_num_threads(cfg.threads)
        self.pcfg = pcfg
        self.spec = FeatureSpec.make(pcfg, cfg.v_min, robot.v_max, robot.w_max, cfg.history)
        self.path = project_path(cfg.models[cfg.policy])
        self.actor = load_actor(self.path, self.spec, cfg.hidden, algo=cfg.policy)
        self.mean = NumpyMLP(self.actor.net)  # the Gaussian's mean, computed in numpy
        self.history = FeatureHistory(1, self.spec)
        k = pcfg.pool
        self.recovery = Recovery(cfg.recovery, pcfg.angles()[k // 2 :: k])
        self._fresh = True

    def reset(self) -> None:
        self._fresh = True
        self.recovery.reset()

    def features(self, obs: LowLevelObs) -> np.ndarray:
        """float32[1, frame_dim]: this tick's frame, as the training env builds it."""
        pooled = np.asarray(obs.pooled, np.float32).reshape(1, -1)
        obst = padded_obstacles(np.asarray(obs.points, np.float32).reshape(-1, 2), self.pcfg)
        sx, sy = obs.subgoal
        return frame_features(
            pooled,
            obst[None],
            np.array([obs.v]),
            np.array([obs.w]),
            np.array([math.hypot(sx, sy)]),
            np.array([math.atan2(sy, sx)]),
            self.spec,
        )

    def act(self, obs: LowLevelObs) -> tuple[float, float]:
        frame = self.features(obs)
        if not np.isfinite(frame).all():
            raise ValueError("learned policy: non-finite observation (scan, odometry or sub-goal)")
        if self._fresh:
            self.history.fill(np.array([0]), frame)
            self._fresh = False
        else:
            self.history.push(frame)
        a = self.mean(self.history.obs())
        v, w = to_command(a, self.spec.v_min, self.spec.v_max, self.spec.w_max)[0]
        return self.recovery.filter((float(v), float(w)), obs.v, obs.pooled)


MOTION_POLICIES = ("dwa", "cpo", "ppo")


def with_policy(cfg: LowLevelConfig, policy: str, model: str = "") -> LowLevelConfig:
    """``cfg`` set to run ``policy``, with the weights file ``model`` instead of the one
    ``cfg.models`` names for it ("": that one; a file for a classical policy is refused)."""
    if not model:
        return dataclasses.replace(cfg, policy=policy)
    if policy not in cfg.models:
        raise ConfigError(
            "lowlevel_model",
            "",
            f"a motion model file needs a learned motion policy ({', '.join(cfg.models)}), "
            f"not {policy!r}",
        )
    return dataclasses.replace(cfg, policy=policy, models={**cfg.models, policy: model})


def make_motion_policy(
    cfg: LowLevelConfig, pcfg: PerceptionConfig, robot: RobotProfile | None = None
) -> MotionPolicy:
    robot = robot or load_robot(cfg.robot)
    if cfg.policy == "dwa":
        return DWAPolicy(cfg, pcfg, robot)
    if cfg.policy in cfg.models:
        return LearnedPolicy(cfg, pcfg, robot)
    raise ValueError(
        f"unknown motion policy {cfg.policy!r} (available: dwa, {', '.join(cfg.models)})"
    )


XY = TypeVar("XY", float, np.ndarray)


def subgoal_in_robot_frame(
    pose: tuple[float, float, float] | np.ndarray, x: XY, y: XY
) -> tuple[XY, XY]:
    """Odom-frame point (or arrays of points) -> robot frame (x forward, y left)."""
    dx, dy = x - pose[0], y - pose[1]
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return c * dx + s * dy, -s * dx + c * dy
