"""Low-level controller core: (perception, odometry, sub-goal) -> (v, w), with a pluggable
motion policy chosen by name. Shared by the lowlevel service and in-process evaluation."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol, TypeVar

import numpy as np

from zenav.config import ROOT, load, project_path
from zenav.errors import ConfigError, ModelError
from zenav.perception.core import PerceptionConfig, padded_obstacles
from zenav.policy.dwa import DWA, Detour, DWAConfig, ProgressClock, subgoal_in_odom
from zenav.policy.features import (
    FeatureHistory,
    FeatureSpec,
    MoverHistory,
    MoverTest,
    frame_features,
    to_command,
)
from zenav.policy.recovery import Recovery, RecoveryConfig
from zenav.policy.watchdog import Watchdog, WatchdogConfig
from zenav.sim.robot import RobotProfile, load_robot

if TYPE_CHECKING:
    from zenav.policy.modelfile import NumpyMLP


@dataclass(frozen=True)
class CrowdConfig:
    """A second model of a learned policy, run while moving objects are near (an addition to
    the paper, docs/learning.md). models: the crowd model of each learned policy (none: the
    policy runs its one model throughout). tracking: the safety config whose tracker settings
    (clustering, association, gains) find the moving objects in the scan. moving_speed [m/s]:
    a track this fast, min_travel [m] from where it was first seen (a static object's
    centroid shifts as the robot passes it, never far), is moving. distance [m]: one this near
    the robot (centre to centre) selects the crowd model ... hold_s [s]: ... until none has
    been for this long. detector: "track" (the above) or "freespace": something moved in where
    the scan ``lag`` ticks before saw through, i.e. at least ``min_run`` consecutive returns
    within ``distance`` lie ``free_margin`` [m] or more nearer than that scan's ray toward them
    (and its neighbours') reached; static returns never do, whatever the robot's motion.
    patience_s [s]: when the crowd model has been in charge this long without bringing the
    robot ``patience_progress`` [m] nearer its sub-goal (a robot frozen in a crowd), the
    shipped model takes over for ``bold_s`` [s], then the crowd model again (0: off); a
    sub-goal that moved more than ``new_subgoal`` [m] in the odometry frame is a new one."""

    models: dict[str, str] = field(default_factory=dict)
    tracking: str = "config/safety.yaml"
    moving_speed: float = 0.2
    min_travel: float = 0.8
    distance: float = 3.0
    hold_s: float = 2.0
    detector: str = "freespace"
    lag: int = 3
    free_margin: float = 0.15
    min_run: int = 4
    patience_s: float = 0.0
    patience_progress: float = 0.5
    bold_s: float = 3.0
    new_subgoal: float = 0.25

    def __post_init__(self) -> None:
        if self.detector not in ("track", "freespace"):
            raise ValueError("crowd.detector must be 'track' or 'freespace'")
        if self.lag < 1 or self.min_run < 1 or self.free_margin < 0:
            raise ValueError("crowd: need lag >= 1, min_run >= 1 and free_margin >= 0")
        if min(self.patience_s, self.patience_progress, self.bold_s, self.new_subgoal) < 0:
            raise ValueError(
                "crowd: patience_s, patience_progress, bold_s and new_subgoal must be >= 0"
            )

    @property
    def test(self) -> MoverTest:
        """The free-space test of ``detector: freespace``."""
        return MoverTest(self.lag, self.free_margin, self.min_run, self.distance)


@dataclass(frozen=True)
class LowLevelConfig:
    """policy: motion policy ("dwa", "cpo" or "ppo"). robot: profile whose limits bound the
    commands. dwa: DWA parameters. models: model file of each learned policy. hidden,
    history, v_min: what the learned policies were trained with (checked against the model's
    metadata on load). recovery: what the learned
    policies do when pinned against an obstacle (zenav/policy/recovery.py). crowd: the learned
    policies' second model among moving objects (``CrowdConfig``). watchdog: DWA drives
    where the learned policy brings the robot no nearer its sub-goal
    (zenav/policy/watchdog.py; off by default)."""

    policy: str = "dwa"
    robot: str = "sim"
    dwa: DWAConfig = field(default_factory=DWAConfig)
    models: dict[str, str] = field(
        default_factory=lambda: {
            "cpo": "models/lowlevel_cpo.safetensors",
            "ppo": "models/lowlevel_ppo.safetensors",
        }
    )
    hidden: list[int] = field(default_factory=lambda: [256, 256])
    history: int = 4
    v_min: float = 0.0
    recovery: RecoveryConfig = field(default_factory=RecoveryConfig)
    crowd: CrowdConfig = field(default_factory=CrowdConfig)
    watchdog: WatchdogConfig = field(default_factory=WatchdogConfig)


def load_lowlevel_config(path: str = "config/lowlevel.yaml") -> LowLevelConfig:
    return load(LowLevelConfig, ROOT / path)


@dataclass(frozen=True)
class LowLevelObs:
    """One control tick: policy-geometry ranges float32[n] [m], pooled float32[36] [m],
    obstacles float32[k, 2] (d, theta), odometry twist (v [m/s], w [rad/s]), sub-goal in the
    robot frame (x, y) [m]; the odometry pose (x, y, yaw) and its time [s], which only a policy
    with a crowd switch reads (as it reads the full scan: :func:`reads_scan`)."""

    ranges: np.ndarray
    pooled: np.ndarray
    points: np.ndarray
    v: float
    w: float
    subgoal: tuple[float, float]
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    stamp: float = 0.0


class MotionPolicy(Protocol):
    #: act reads the crowd switch as the scans before this tick left it, unless :meth:`prepare`
    #: ran for this tick (real time: the service updates it once the command is out)
    switch_behind: bool

    def act(self, obs: LowLevelObs) -> tuple[float, float]: ...
    def reset(self) -> None: ...
    def prepare(
        self, ranges: np.ndarray, pose: tuple[float, float, float], stamp: float
    ) -> None: ...


class DWAPolicy:
    """DWA with its detour toward the sub-goal. ``compiled``: its numba scorer (False: the
    numpy one, for a process that must not load numba)."""

    def __init__(
        self,
        cfg: LowLevelConfig,
        pcfg: PerceptionConfig,
        robot: RobotProfile,
        compiled: bool = True,
    ) -> None:
        self.dwa = DWA(cfg.dwa, robot, compiled)
        self.detour = Detour(cfg.dwa.detour, robot.radius)
        self.angles = pcfg.angles()
        self.switch_behind = False  # no crowd switch

    def reset(self) -> None:
        self.detour.reset()

    def prepare(self, ranges: np.ndarray, pose: tuple[float, float, float], stamp: float) -> None:
        pass  # DWA has nothing to do before the tick's observation

    def act(self, obs: LowLevelObs) -> tuple[float, float]:
        goal = self.detour.goal(obs.pose, obs.stamp, obs.subgoal, obs.ranges, self.angles)
        return self.dwa.calc_control(obs.ranges, self.angles, obs.v, obs.w, goal)


class CrowdSwitch:
    """Whether moving objects are near, from the scan and odometry alone (nothing from a
    simulator's truth): by ``cfg.detector``, returns where an earlier scan saw through, or the
    safety filter's tracks; held for ``hold_s`` after the last sighting (``CrowdConfig``)."""

    def __init__(self, cfg: CrowdConfig, pcfg: PerceptionConfig) -> None:
        from zenav.safety.core import Tracker, load_safety_config

        self.cfg = cfg
        #: the safety filter's tracker, for ``detector: track`` only
        self.tracker = (
            Tracker(load_safety_config(cfg.tracking)) if cfg.detector == "track" else None
        )
        #: the scans the free-space test compares, for ``detector: freespace`` only
        self.freespace = (
            MoverHistory(1, pcfg, cfg.test, compiled=False) if cfg.detector == "freespace" else None
        )
        self.angles = pcfg.angles().astype(np.float64)
        self.reset()

    def reset(self) -> None:
        if self.tracker is not None:
            self.tracker.reset()
        if self.freespace is not None:
            self.freespace.restart(np.array([0]))
        self.last_seen = -math.inf
        self.active = False

    def _moved_in(self, r: np.ndarray, pose: tuple[float, float, float]) -> bool:
        """Free-space test against the scan ``lag`` ticks before (see ``CrowdConfig``)."""
        fs = self.freespace
        assert fs is not None  # built for detector: freespace
        return bool(fs.update(np.array([0]), r[None], np.array([pose], np.float64)).any())

    def _tracked(self, r: np.ndarray, pose: tuple[float, float, float], stamp: float) -> bool:
        from zenav.safety.core import scan_returns

        tr = self.tracker
        assert tr is not None  # built for detector: track
        tracks = tr.update(scan_returns(r, self.angles, pose), stamp, (pose[0], pose[1]))
        fast = np.hypot(tracks[:, 2], tracks[:, 3]) >= self.cfg.moving_speed
        went = np.hypot(tracks[:, 0] - tr.origin[:, 0], tracks[:, 1] - tr.origin[:, 1])
        near = np.hypot(tracks[:, 0] - pose[0], tracks[:, 1] - pose[1]) <= self.cfg.distance
        return bool((fast & near & (went >= self.cfg.min_travel)).any())

    def update(self, ranges: np.ndarray, pose: tuple[float, float, float], stamp: float) -> bool:
        r = np.asarray(ranges, np.float64)
        if r.shape != self.angles.shape:
            raise ValueError(
                f"crowd switch: scan of {r.size} beams, expected {self.angles.size} "
                "(the learned policy's crowd model needs the full scan)"
            )
        moving = (
            self._moved_in(r, pose)
            if self.cfg.detector == "freespace"
            else self._tracked(r, pose, stamp)
        )
        if moving:
            self.last_seen = stamp
        self.active = self.held(stamp)
        return self.active

    def held(self, stamp: float) -> bool:
        """Whether the switch is on at ``stamp`` by the scans it has seen so far."""
        return stamp - self.last_seen <= self.cfg.hold_s


class Patience:
    """The crowd model's patience (``CrowdConfig.patience_s``): ``crowd(...)`` says whether
    the crowd model, which the switch has selected, keeps charge this tick, or the shipped
    model drives for ``bold_s`` because the robot has not come ``patience_progress`` nearer
    its sub-goal in the last ``patience_s`` of the crowd model's charge. A new sub-goal starts
    the count afresh."""

    def __init__(self, cfg: CrowdConfig) -> None:
        self.cfg = cfg
        self.reset()

    def reset(self) -> None:
        #: since the sub-goal (odom frame, held from the last progress) came nearer
        cfg = self.cfg
        self.clock = ProgressClock(cfg.patience_progress, cfg.new_subgoal, follow_goal=True)
        self.bold_until = -math.inf

    def crowd(self, switch_on: bool, obs: LowLevelObs) -> bool:
        cfg = self.cfg
        goal = subgoal_in_odom(obs.pose, obs.subgoal)
        d, t = math.hypot(*obs.subgoal), obs.stamp
        self.clock.update(goal, d, t)
        if not switch_on or t < self.bold_until:
            # the count runs only while the crowd model has charge, from the last progress
            self.clock.restart(d, t, goal)
            return False
        if cfg.patience_s > 0 and self.clock.idle(t) >= cfg.patience_s:
            self.bold_until = t + cfg.bold_s
            return False
        return True


class LearnedPolicy:
    """A trained actor (CPO or PPO) behind the paper's observation, with its own frame history
    (reset on every new goal). Deterministic: the Gaussian's mean. With a crowd model
    (``CrowdConfig``) the mean of that actor is taken while the ``CrowdSwitch`` is on; both see
    the same history."""

    def __init__(self, cfg: LowLevelConfig, pcfg: PerceptionConfig, robot: RobotProfile) -> None:
        from zenav.policy.modelfile import read_actor_mean

        self.pcfg = pcfg
        self.path = project_path(cfg.models[cfg.policy])
        spec = FeatureSpec.make(pcfg, cfg.v_min, robot.v_max, robot.w_max, cfg.history)
        #: the layout the config fixes, with the mover flags the model reads if it does
        #: the Gaussian's mean, computed in numpy (torch is never imported here)
        self.mean, self.spec = read_actor_mean(self.path, spec, cfg.hidden, cfg.policy)
        #: the crowd model's mean and its switch, when ``cfg.crowd`` names one for this policy
        self.crowd: tuple[NumpyMLP, CrowdSwitch] | None = None
        #: the frame layout of the history: with mover flags if either model reads them (they
        #: come last in a frame, so a model without them reads each frame's head)
        self.frame_spec = self.spec
        self.crowd_dim = self.spec.frame_dim
        crowd_model = cfg.crowd.models.get(cfg.policy, "")
        if crowd_model:
            self.crowd_path = project_path(crowd_model)
            crowd_mean, crowd_spec = read_actor_mean(self.crowd_path, spec, cfg.hidden, cfg.policy)
            if crowd_spec.movers and self.spec.movers and crowd_spec != self.spec:
                raise ModelError(
                    f"{self.crowd_path}: reads mover flags by another test than {self.path}"
                )
            self.crowd = (crowd_mean, CrowdSwitch(cfg.crowd, pcfg))
            self.patience = Patience(cfg.crowd)
            self.crowd_dim = crowd_spec.frame_dim
            if crowd_spec.movers:
                self.frame_spec = crowd_spec
        self.history = FeatureHistory(1, self.frame_spec)
        test = self.frame_spec.mover_test
        # one scan a tick: the numpy test (the compiled one would load numba, LLVM and scipy)
        self.movers = None if test is None else MoverHistory(1, pcfg, test, compiled=False)
        k = pcfg.pool
        self.recovery = Recovery(cfg.recovery, pcfg.angles()[k // 2 :: k])
        #: DWA toward the same sub-goal where this policy makes no progress (None: off); its
        #: numpy scorer, so a learned policy's process loads no numba (in evaluation too: the
        #: graph and one process drive alike)
        self.watchdog = (
            Watchdog(cfg.watchdog, DWAPolicy(cfg, pcfg, robot, compiled=False))
            if cfg.watchdog.enabled
            else None
        )
        self._fresh = True
        #: (stamp, crowd switch on) of the tick :meth:`prepare` ran for, until ``act`` reads it
        self._prepared: tuple[float, bool] | None = None
        self.switch_behind = False

    def reset(self) -> None:
        self._fresh = True
        self._prepared = None
        self.recovery.reset()
        if self.watchdog is not None:
            self.watchdog.reset()
        if self.crowd is not None:
            self.crowd[1].reset()
            self.patience.reset()
        if self.movers is not None:
            self.movers.restart(np.array([0]))

    def features(self, obs: LowLevelObs) -> np.ndarray:
        """float32[1, frame_dim]: this tick's frame, as the training env builds it (in the
        history's layout, ``frame_spec``)."""
        pooled = np.asarray(obs.pooled, np.float32).reshape(1, -1)
        obst = padded_obstacles(np.asarray(obs.points, np.float32).reshape(-1, 2), self.pcfg)
        sx, sy = obs.subgoal
        movers = None
        if self.movers is not None:
            r = np.asarray(obs.ranges, np.float64).reshape(1, -1)
            if r.shape[1] != self.pcfg.beams:
                raise ValueError(
                    f"learned policy: scan of {r.shape[1]} beams, expected {self.pcfg.beams} "
                    "(its model reads mover flags from the full scan)"
                )
            movers = self.movers.update(np.array([0]), r, np.array([obs.pose], np.float64))
        return frame_features(
            pooled,
            obst[None],
            np.array([obs.v]),
            np.array([obs.w]),
            np.array([math.hypot(sx, sy)]),
            np.array([math.atan2(sy, sx)]),
            self.frame_spec,
            movers,
        )

    def prepare(self, ranges: np.ndarray, pose: tuple[float, float, float], stamp: float) -> None:
        """The crowd switch's update for the tick at ``stamp``, from its scan and odometry alone:
        in lockstep ahead of :meth:`act` (the service runs it as soon as those are in), and
        ``act`` with an observation of the same stamp then reads it instead of updating the
        switch itself; with ``switch_behind`` (real time) after the tick's ``act``, for the
        ticks after it. A reset in between discards it. Without a crowd model: nothing."""
        if self.crowd is not None:
            self._prepared = (stamp, self.crowd[1].update(ranges, pose, stamp))

    def _crowd_seen(self, obs: LowLevelObs) -> bool:
        """Whether the crowd switch is on this tick: as prepared for its stamp, else as the
        earlier scans left it (``switch_behind``), else updated now."""
        assert self.crowd is not None
        prepared, self._prepared = self._prepared, None
        if prepared is not None and prepared[0] == obs.stamp:
            return prepared[1]
        if self.switch_behind:
            return self.crowd[1].held(obs.stamp)
        return self.crowd[1].update(obs.ranges, obs.pose, obs.stamp)

    def act(self, obs: LowLevelObs) -> tuple[float, float]:
        frame = self.features(obs)
        if not np.isfinite(frame).all():
            raise ValueError("learned policy: non-finite observation (scan, odometry or sub-goal)")
        if self._fresh:
            self.history.fill(np.array([0]), frame)
            self._fresh = False
        else:
            self.history.push(frame)
        mean, dim = self.mean, self.spec.frame_dim
        if self.crowd is not None and self.patience.crowd(self._crowd_seen(obs), obs):
            mean, dim = self.crowd[0], self.crowd_dim
        a = mean(self.history.buf[:, :, :dim].reshape(1, -1))
        v, w = to_command(a, self.spec.v_min, self.spec.v_max, self.spec.w_max)[0]
        cmd = self.recovery.filter((float(v), float(w)), obs.v, obs.pooled)
        return cmd if self.watchdog is None else self.watchdog.act(obs, cmd)


MOTION_POLICIES = ("dwa", "cpo", "ppo")


def reads_scan(cfg: LowLevelConfig) -> bool:
    """Whether ``cfg``'s motion policy needs the full scan: DWA, or a learned policy with a
    crowd model (its switch finds moving objects in the scan), with the watchdog on (its DWA),
    or whose model reads mover flags (by the model file's metadata)."""
    if cfg.policy == "dwa" or cfg.crowd.models.get(cfg.policy):
        return True
    if cfg.watchdog.enabled and cfg.policy in cfg.models:  # its DWA reads the full scan
        return True
    if cfg.policy not in cfg.models:
        return False
    from zenav.policy.modelfile import read_model

    spec = read_model(project_path(cfg.models[cfg.policy]))[1].get("spec")
    return isinstance(spec, dict) and bool(spec.get("movers"))


def reads_obstacles(cfg: LowLevelConfig) -> bool:
    """Whether ``cfg``'s motion policy waits for perception's obstacle encoding: a learned
    policy that does not read the scan. One that reads the scan (:func:`reads_scan`) encodes
    the obstacles from it with perception's own functions, so that the control path runs
    scan -> lowlevel -> safety without waiting a hop for perception."""
    return cfg.policy != "dwa" and not reads_scan(cfg)


def with_policy(
    cfg: LowLevelConfig, policy: str, model: str = "", crowd_model: str = ""
) -> LowLevelConfig:
    """``cfg`` set to run ``policy``, with the weights file ``model`` instead of the one
    ``cfg.models`` names for it ("": that one; a file for a classical policy is refused), and
    the crowd model ``crowd_model`` instead of the one ``cfg.crowd`` names ("": that one;
    "none": no crowd model, the one model throughout)."""
    for what, f in (("lowlevel_model", model), ("crowd_model", crowd_model)):
        if f and policy not in cfg.models:
            raise ConfigError(
                what,
                "",
                f"a motion model file needs a learned motion policy ({', '.join(cfg.models)}), "
                f"not {policy!r}",
            )
    cfg = dataclasses.replace(cfg, policy=policy)
    if model:
        cfg = dataclasses.replace(cfg, models={**cfg.models, policy: model})
    if crowd_model:
        crowd = {k: v for k, v in cfg.crowd.models.items() if k != policy}
        if crowd_model != "none":
            crowd[policy] = crowd_model
        cfg = dataclasses.replace(cfg, crowd=dataclasses.replace(cfg.crowd, models=crowd))
    return cfg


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
