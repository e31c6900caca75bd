"""High-level planner core: holds the goal, runs the paper's sub-goal update rule, and asks a
pluggable sub-goal policy for the next sub-goal.

Update rule (paper, Sec. III-B): a new sub-goal is chosen when a new goal arrives, when the
robot comes within d_u of the current sub-goal (d_u from the congestion C^t), or when it has not
come within d_u for ``forced_update_s`` of sim time. The last leg: when the goal is within
lidar range and in clear line of sight, the goal itself is the sub-goal. The goal is reached
within ``goal_tolerance``; a goal not reached within ``time_limit_s`` of sim time fails.
Times are message stamps (sim time), never the wall clock.
"""

from __future__ import annotations

import collections
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from zenav.config import ROOT, load
from zenav.perception.core import (
    LoMapHistory,
    PerceptionConfig,
    goal_in_sight,
    lomap_line_hits,
    occupied_near,
    sector_polar,
)
from zenav.policy.lowlevel import subgoal_in_robot_frame

Point = tuple[float, float]


@dataclass(frozen=True)
class HighLevelConfig:
    """policy: sub-goal policy name ("direct", "ddqn" once trained, "local": the mapless
    local planner of :mod:`zenav.planning.local`; "oracle", "oracle-sectors": evaluation only). goal_tolerance: reached
    within this [m] (paper: 0.5). forced_update_s: new sub-goal after this much sim time
    without reaching d_u [s] (paper: 30). time_limit_s: a goal fails after this much sim time
    [s]. history: LOMaps kept at decisions (paper: 4). final_leg: drive straight to a goal in
    clear line of sight within range. final_leg_watch: look for that sight in every tick's
    LOMap, not only at decisions (:meth:`HighLevel.see`: a map that shows it makes the next tick a
    decision, since maps come off the command's path). direct_range: the direct policy clips the
    goal to this distance along its bearing [m] (the lidar range). oracle_step: path sampling of the
    map-based reference policy [m]. model, hidden, channels, goal_scale, goal_sigma, trail,
    trail_sigma: the ddqn policy's weights and what they were trained with (checked on load);
    threads: torch threads of the raw-lidar ablation's network (the LOMap one runs in numpy).
    tie_margin: ddqn: among the allowed sectors whose Q is within this of the best, the one
    the local planner (config/local_planner.yaml) puts nearest the goal over the current
    LOMap (:class:`~zenav.planning.local.LocalTieBreak`; 0: the plain argmax, the paper's).
    lost_sight_ticks: a new sub-goal when this many tick maps in a row show the straight line
    from the robot to its sub-goal through an occupied cell (:meth:`HighLevel.see`): the robot
    has drifted off the line it was given and would push at what now stands between (0: off,
    the paper's rule; an addition). lost_tie_margin: ddqn: the tie margin on those decisions
    (0: ``tie_margin``'s; one wider than the network's values ever spread, e.g. 1000: the local
    planner's pick among every allowed sector). lost_static_ticks: count only the line's occupied
    cells that the map this many ticks before showed occupied too, in the odometry frame (one
    cell of slack): what stands still, not walkers crossing the line (0: every occupied cell)."""

    policy: str = "direct"
    goal_tolerance: float = 0.5
    forced_update_s: float = 30.0
    time_limit_s: float = 300.0
    history: int = 4
    final_leg: bool = True
    final_leg_watch: bool = False
    direct_range: float = 6.0
    oracle_step: float = 0.1
    model: str = "models/highlevel_ddqn.safetensors"
    hidden: int = 256
    channels: list[int] = field(default_factory=lambda: [16, 32, 32])
    goal_sigma: float = 0.0
    goal_scale: float = 20.0
    trail: int = 0
    trail_sigma: float = 0.0
    threads: int = 1
    tie_margin: float = 0.0
    lost_sight_ticks: int = 0
    lost_tie_margin: float = 0.0
    lost_static_ticks: int = 0

    def validate(self) -> None:
        if self.tie_margin < 0:
            raise ValueError("tie_margin must be >= 0 (0: the plain argmax)")
        if self.lost_sight_ticks < 0 or self.lost_static_ticks < 0:
            raise ValueError("lost_sight_ticks and lost_static_ticks must be >= 0 (0: off)")
        if not self.lost_tie_margin >= 0:
            raise ValueError("lost_tie_margin must be >= 0 (0: tie_margin's)")
        if (
            min(self.goal_tolerance, self.forced_update_s, self.time_limit_s, self.direct_range)
            <= 0
            or self.history < 1
        ):
            raise ValueError("tolerances, times and direct_range must be positive, history >= 1")


def load_highlevel_config(path: str = "config/highlevel.yaml") -> HighLevelConfig:
    return load(HighLevelConfig, ROOT / path)


@dataclass(frozen=True)
class HighLevelObs:
    """What a sub-goal policy sees: LOMap stack uint8[k, H, W] (newest first), sector mask
    bool[225], goal polar (d [m], theta [rad]) in the robot frame, the odom pose, and where the
    robot was at this goal's previous decisions (odom frame, newest first; the learned policy
    with a trail sees them relative to the pose, the map-based reference uses the pose), and why
    the decision is due (:meth:`HighLevel._due`'s reason)."""

    lomaps: np.ndarray
    mask: np.ndarray
    goal_polar: tuple[float, float]
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    visited: tuple[Point, ...] = ()
    reason: str = ""


#: Where an unused trail slot lies, robot frame [m]: so far off the map that its plane is 0.
TRAIL_PAD = 1e3


def trail_points(
    pose: tuple[float, float, float] | np.ndarray, visited: Sequence[Point] | np.ndarray, k: int
) -> np.ndarray:
    """float32[k, 2]: the first ``k`` of ``visited`` (odom frame, newest first) in the robot
    frame of ``pose``; slots beyond them at (:data:`TRAIL_PAD`, :data:`TRAIL_PAD`)."""
    out = np.full((k, 2), TRAIL_PAD, np.float32)
    pts = np.asarray(visited, np.float64).reshape(-1, 2)[:k]
    if len(pts):
        out[: len(pts), 0], out[: len(pts), 1] = subgoal_in_robot_frame(pose, pts[:, 0], pts[:, 1])
    return out


class SubgoalPolicy(Protocol):
    def choose(self, obs: HighLevelObs) -> tuple[float, float, int]:
        """A sub-goal as robot-frame polar (d, theta) and its sector (-1 for none)."""
        ...


class DirectPolicy:
    """The paper's "low-level only" configuration: the goal itself, clipped into lidar range
    along its bearing."""

    def __init__(self, max_range: float) -> None:
        self.max_range = max_range

    def choose(self, obs: HighLevelObs) -> tuple[float, float, int]:
        d, th = obs.goal_polar
        return min(d, self.max_range), th, -1


def goal_features(d: float, theta: float, goal_scale: float) -> np.ndarray:
    """The learned sub-goal policy's goal input: float32[3] (d / goal_scale clipped to 1,
    cos theta, sin theta)."""
    return np.array([min(d / goal_scale, 1.0), math.cos(theta), math.sin(theta)], np.float32)


class OraclePathPolicy:
    """The map-based upper bound of evaluation (it knows the map; deployment never has it):
    the farthest point of the shortest path within ``max_range`` that the robot can drive to
    in a straight line. ``set_path`` gives it the episode's path (odom frame)."""

    def __init__(
        self, max_range: float, line_of_sight: Callable[[Point, Point], bool], step: float
    ) -> None:
        self.max_range = max_range
        self.step = step
        self.los = line_of_sight
        self.path = np.zeros((0, 2))
        self.dense = self.path

    def set_path(self, path: np.ndarray, line_of_sight: Callable[[Point, Point], bool]) -> None:
        # the oracle module (numba) is imported here, not with this one: the highlevel
        # service running the learned policy need not load numba
        from zenav.planning.oracle import densify

        self.path = np.asarray(path, np.float64).reshape(-1, 2)
        self.dense = densify(self.path, self.step) if len(self.path) else self.path
        self.los = line_of_sight

    def choose(self, obs: HighLevelObs) -> tuple[float, float, int]:
        x, y, _ = obs.pose
        if len(self.path) == 0:
            return min(obs.goal_polar[0], self.max_range), obs.goal_polar[1], -1
        dense = self.dense
        d = np.hypot(dense[:, 0] - x, dense[:, 1] - y)
        k0 = int(np.argmin(d))  # where on the path the robot is
        best = dense[min(k0 + 1, len(dense) - 1)]
        for k in range(k0, len(dense)):
            if d[k] > self.max_range:
                break
            if self.los((x, y), (float(dense[k, 0]), float(dense[k, 1]))):
                best = dense[k]
        dist, th = to_polar(obs.pose, float(best[0]), float(best[1]))
        return dist, th, -1


def nearest_sector(
    polar: np.ndarray,
    allowed: np.ndarray,
    pose: Sequence[float] | np.ndarray,
    distance: Callable[[float, float], float],
) -> int:
    """Of the ``allowed`` sector indices, the one whose point (``polar``: d, theta in the
    robot frame) has the smallest ``distance`` (to the goal, on the map) from ``pose``."""
    x, y, yaw = pose[0], pose[1], pose[2]
    a = yaw + polar[allowed, 1]
    xs = x + polar[allowed, 0] * np.cos(a)
    ys = y + polar[allowed, 0] * np.sin(a)
    vals = [distance(float(u), float(v)) for u, v in zip(xs, ys, strict=True)]
    return int(allowed[int(np.argmin(vals))])


class OracleSectorPolicy:
    """The sub-goal mask's upper bound (evaluation only: it knows the map): the allowed sector
    whose point lies nearest the goal by the map's shortest-path distance, the greedy oracle
    the sub-goal env is checked with (``HighLevelEnv.oracle_action``), here in the deployed
    loop. What a sub-goal policy choosing one step at a time among the same sectors could
    reach. ``set_distance`` gives it the episode's distance function (odom frame)."""

    def __init__(self, polar: np.ndarray, fallback: SubgoalPolicy) -> None:
        self.polar = polar
        self.fallback = fallback
        self.distance: Callable[[float, float], float] | None = None

    def set_distance(self, distance: Callable[[float, float], float]) -> None:
        self.distance = distance

    def choose(self, obs: HighLevelObs) -> tuple[float, float, int]:
        allowed = np.flatnonzero(np.asarray(obs.mask, bool))
        if self.distance is None or len(allowed) == 0:
            return self.fallback.choose(obs)
        k = nearest_sector(self.polar, allowed, obs.pose, self.distance)
        return float(self.polar[k, 0]), float(self.polar[k, 1]), k


@dataclass(frozen=True)
class Decision:
    """One high-level tick: the sub-goal (odom frame), why, and the navigation state."""

    x: float
    y: float
    sector: int
    reason: str
    active: bool
    state: str  # idle | navigating | reached | failed
    distance: float  # to the goal [m]
    subgoals: int
    new: bool  # a sub-goal was chosen on this tick


def to_polar(pose: tuple[float, float, float], x: float, y: float) -> tuple[float, float]:
    """Odom-frame point -> robot-frame polar (d, theta)."""
    dx, dy = x - pose[0], y - pose[1]
    th = math.atan2(dy, dx) - pose[2]
    return math.hypot(dx, dy), (th + math.pi) % (2 * math.pi) - math.pi


class HighLevel:
    """The high-level planner core, shared by the service and in-process evaluation."""

    def __init__(self, cfg: HighLevelConfig, pcfg: PerceptionConfig, policy: SubgoalPolicy) -> None:
        self.cfg = cfg
        self.pcfg = pcfg
        self.policy = policy
        self.polar = sector_polar(pcfg)
        self.history = LoMapHistory(cfg.history)
        self.goal: tuple[float, float] | None = None
        self.goal_id = 0
        self.state = "idle"
        self.time_limit = cfg.time_limit_s
        self._reset_goal_state()

    def _reset_goal_state(self) -> None:
        self.subgoal: tuple[float, float] | None = None
        self.sector = -1
        self.final = False
        self.chosen_at = 0.0
        self.goal_at: float | None = None
        self.count = 0
        self.history.reset()
        self.visited: list[Point] = []  # where this goal's last decisions were, newest first
        self.sighted = False  # a tick's LOMap showed the goal in clear sight (see)
        self.lost = 0  # tick maps in a row that showed the line to the sub-goal blocked (see)
        # the last lost_static_ticks tick maps with their poses, oldest first (see)
        self.seen: collections.deque[tuple[tuple[float, float, float], np.ndarray]] = (
            collections.deque(maxlen=max(self.cfg.lost_static_ticks, 1))
        )

    def set_goal(self, x: float, y: float, goal_id: int, time_limit_s: float | None = None) -> None:
        """A new goal (odom frame): the next tick chooses a sub-goal for it. ``time_limit_s``
        overrides the configured limit for this goal (evaluation scales it with the task)."""
        self.goal = (float(x), float(y))
        self.goal_id = goal_id
        self.state = "navigating"
        self.time_limit = self.cfg.time_limit_s if time_limit_s is None else time_limit_s
        self._reset_goal_state()

    def cancel(self) -> None:
        self.goal = None
        self.state = "idle"
        self._reset_goal_state()

    def _choose(
        self,
        t: float,
        pose: tuple[float, float, float],
        lomap: np.ndarray,
        mask: np.ndarray,
        reason: str,
    ) -> str:
        assert self.goal is not None
        gd, gth = to_polar(pose, *self.goal)
        stack = self.history.push(lomap)
        if self.cfg.final_leg and self._in_sight(pose, lomap):
            self.subgoal, self.sector, self.final = self.goal, -1, True
            reason = "final"
        else:
            obs = HighLevelObs(stack, mask, (gd, gth), pose, tuple(self.visited), reason)
            d, th, sector = self.policy.choose(obs)
            a = pose[2] + th
            self.subgoal = (pose[0] + d * math.cos(a), pose[1] + d * math.sin(a))
            self.sector = sector
        self.chosen_at = t
        self.count += 1
        self.sighted = False
        self.lost = 0
        self.visited.insert(0, (float(pose[0]), float(pose[1])))
        del self.visited[self.cfg.trail :]  # as many as the policy sees
        return reason

    def _due(self, t: float, pose: tuple[float, float, float], update_distance: float) -> str:
        """Why a new sub-goal is due now by the update rule ("" when none is), goal active."""
        if self.subgoal is None:
            return "new_goal"
        if (
            not self.final
            and math.hypot(self.subgoal[0] - pose[0], self.subgoal[1] - pose[1]) < update_distance
        ):
            return "reached"
        if t - self.chosen_at >= self.cfg.forced_update_s:
            return "timeout"
        if self.sighted and not self.final:
            return "sighted"
        if self.cfg.lost_sight_ticks and self.lost >= self.cfg.lost_sight_ticks:
            return "lost"
        return ""

    def wants_sight(self, pose: tuple[float, float, float]) -> bool:
        """Whether :meth:`see` could change anything with a map taken at ``pose``: watching
        for the final leg, a goal being driven to by other sub-goals, within range; or
        watching the line to the policy's sub-goal (``lost_sight_ticks``)."""
        return self._watches_goal(pose) or self._watches_line()

    def _watches_line(self) -> bool:
        return (
            self.cfg.lost_sight_ticks > 0
            and self.goal is not None
            and self.state == "navigating"
            and self.subgoal is not None
            and not self.final
        )

    def _watches_goal(self, pose: tuple[float, float, float]) -> bool:
        return (
            self.cfg.final_leg
            and self.cfg.final_leg_watch
            and self.goal is not None
            and self.state == "navigating"
            and self.subgoal is not None
            and not self.final
            and not self.sighted
            and math.hypot(self.goal[0] - pose[0], self.goal[1] - pose[1]) <= self.pcfg.range_max
        )

    def see(self, pose: tuple[float, float, float], lomap: np.ndarray) -> bool:
        """A tick's LOMap, taken at ``pose``, after that tick's :meth:`step`: when it shows the
        goal in clear sight within range, the next tick is a decision ("sighted"): the last leg
        if that tick's map still shows the goal, else the policy's sub-goal from there (the
        policy looks only when its sub-goal is reached, and may otherwise drive past a door
        that shows the goal). Returns whether it did. Watching the line to the sub-goal, it
        counts the maps in a row that show that line blocked (:func:`lomap_line_hits`; with
        ``lost_static_ticks``, only by what :meth:`_stood_there` says stood there then too)."""
        if self._watches_line():
            assert self.subgoal is not None
            hits = lomap_line_hits(lomap, *to_polar(pose, *self.subgoal), self.pcfg)
            k = self.cfg.lost_static_ticks
            blocked = len(hits) > 0
            if k and blocked:
                full = len(self.seen) == k
                blocked = full and self._stood_there(hits, pose, *self.seen[0])
            if k:
                self.seen.append((pose, lomap))
            self.lost = self.lost + 1 if blocked else 0
        if not self._watches_goal(pose):
            return False
        self.sighted = self._in_sight(pose, lomap)
        return self.sighted

    def _stood_there(
        self,
        hits: np.ndarray,
        pose: tuple[float, float, float],
        then: tuple[float, float, float],
        lomap: np.ndarray,
    ) -> bool:
        """Whether any of the robot-frame points ``hits`` float[K, 2], taken at the odometry
        ``pose``, lies within a cell of an occupied cell of the earlier ``lomap`` taken at
        ``then``: something that stood there then too, not a walker that came into the way."""
        c, s = math.cos(pose[2]), math.sin(pose[2])
        x = pose[0] + c * hits[:, 0] - s * hits[:, 1]
        y = pose[1] + s * hits[:, 0] + c * hits[:, 1]
        return occupied_near(lomap, *subgoal_in_robot_frame(then, x, y), self.pcfg)

    def _in_sight(self, pose: tuple[float, float, float], lomap: np.ndarray) -> bool:
        """Whether ``lomap``, taken at ``pose``, shows the goal within range in clear sight."""
        assert self.goal is not None
        return goal_in_sight(lomap, *to_polar(pose, *self.goal), self.pcfg)

    def needs_congestion(self, t: float, pose: tuple[float, float, float]) -> bool:
        """Whether :meth:`step` at this tick could depend on the update distance d_u: False
        when the update rule gives the same answer for every d_u perception can send (within
        [update_min, update_max]), so the tick need not wait for its congestion (``step`` may
        then be given any d_u in that range). Changes nothing."""
        if self.goal is None or self.state in ("reached", "failed") or self.subgoal is None:
            return False  # holding, or a sub-goal is due whatever d_u is (a new goal)
        if self.final:
            return False  # the final leg is not cut short by d_u
        d = math.hypot(self.subgoal[0] - pose[0], self.subgoal[1] - pose[1])
        return self.pcfg.update_min <= d < self.pcfg.update_max

    def needs_map(self, t: float, pose: tuple[float, float, float], update_distance: float) -> bool:
        """Whether :meth:`step` at this tick would choose a sub-goal, and so needs the tick's
        LOMap and mask (otherwise it may be called with None for both). Changes nothing."""
        if self.goal is None or self.state in ("reached", "failed"):
            return False
        if math.hypot(self.goal[0] - pose[0], self.goal[1] - pose[1]) < self.cfg.goal_tolerance:
            return False
        if self.goal_at is not None and t - self.goal_at > self.time_limit:
            return False
        return bool(self._due(t, pose, update_distance))

    def step(
        self,
        t: float,
        pose: tuple[float, float, float],
        lomap: np.ndarray | None,
        mask: np.ndarray | None,
        update_distance: float,
    ) -> Decision:
        """One tick at sim time ``t`` [s] with the robot's odom pose and this tick's perception
        (the maps may be None on a tick :meth:`needs_map` says does not need them)."""
        if self.goal is None or self.state in ("reached", "failed"):
            x, y = self.subgoal or (pose[0], pose[1])
            dist = math.hypot(self.goal[0] - pose[0], self.goal[1] - pose[1]) if self.goal else 0.0
            return Decision(x, y, -1, "hold", False, self.state, dist, self.count, False)
        if self.goal_at is None:
            self.goal_at = t
        dist = math.hypot(self.goal[0] - pose[0], self.goal[1] - pose[1])
        if dist < self.cfg.goal_tolerance:
            self.state = "reached"
            return Decision(
                self.goal[0], self.goal[1], -1, "final", False, "reached", dist, self.count, False
            )
        if t - self.goal_at > self.time_limit:
            self.state = "failed"
            return Decision(pose[0], pose[1], -1, "hold", False, "failed", dist, self.count, False)
        reason = self._due(t, pose, update_distance)
        if reason == "timeout":
            self.final = False
        new = bool(reason)
        if new:
            if lomap is None or mask is None:
                raise ValueError("a sub-goal is due: this tick's LOMap and mask are needed")
            reason = self._choose(t, pose, lomap, mask, reason)
        assert self.subgoal is not None
        return Decision(
            self.subgoal[0],
            self.subgoal[1],
            self.sector,
            reason or "hold",
            True,
            "navigating",
            dist,
            self.count,
            new,
        )


#: The sub-goal policies that know the map: evaluation's references, which the highlevel
#: service, having no map, cannot run.
MAP_POLICIES = ("oracle", "oracle-sectors")


def make_subgoal_policy(
    cfg: HighLevelConfig, pcfg: PerceptionConfig | None = None
) -> SubgoalPolicy:
    """The sub-goal policy named in the config."""
    if cfg.policy == "direct":
        return DirectPolicy(cfg.direct_range)
    if cfg.policy == "oracle":
        return OraclePathPolicy(cfg.direct_range, lambda a, b: True, cfg.oracle_step)
    if cfg.policy == "oracle-sectors":
        from zenav.perception.core import load_perception_config

        return OracleSectorPolicy(
            sector_polar(pcfg or load_perception_config()), DirectPolicy(cfg.direct_range)
        )
    if cfg.policy == "local":
        from zenav.perception.core import load_perception_config
        from zenav.planning.local import LocalPlannerPolicy, load_local_planner_config

        return LocalPlannerPolicy(
            pcfg or load_perception_config(),
            load_local_planner_config(),
            DirectPolicy(cfg.direct_range),
        )
    if cfg.policy == "ddqn":
        from zenav.config import project_path
        from zenav.perception.core import load_perception_config
        from zenav.planning.ddqn import DDQNPolicy, HighLevelSpec

        pcfg = pcfg or load_perception_config()
        spec = HighLevelSpec.make(
            pcfg,
            cfg.history,
            cfg.goal_scale,
            cfg.channels,
            goal_sigma=cfg.goal_sigma,
            trail=cfg.trail,
            trail_sigma=cfg.trail_sigma,
        )
        from zenav.planning.local import LocalTieBreak, load_local_planner_config

        tie_break = lost_tie_break = None
        if cfg.tie_margin > 0:
            tie_break = LocalTieBreak(pcfg, load_local_planner_config(), cfg.tie_margin)
        if cfg.lost_tie_margin > 0:
            lost_tie_break = LocalTieBreak(pcfg, load_local_planner_config(), cfg.lost_tie_margin)
        return DDQNPolicy(
            project_path(cfg.model),
            pcfg,
            spec,
            cfg.hidden,
            cfg.threads,
            tie_break,
            lost_tie_break,
        )
    raise ValueError(
        f"unknown sub-goal policy {cfg.policy!r} (available: direct, ddqn, local, oracle, oracle-sectors)"
    )
