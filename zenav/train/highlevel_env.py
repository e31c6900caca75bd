"""Sub-goal selection on procedural indoor maps: the high-level policy's training env.

One step = one high-level decision. The observation is what the deployed planner sees at a
decision: the LOMaps of this and the previous three decisions (newest first), the goal in
robot-frame polar, and the mask of allowed sectors (:mod:`zenav.perception.core`, the same
code the perception service runs). The action is one of the 225 sectors; the robot then
travels toward that sector's point:

- ``mover: straight`` (idealized, fast): straight along the line, stopping short of contact;
  heading = the direction of travel.
- ``mover: policy``: the trained low-level policy drives the fast simulator toward the point
  for at most ``policy_steps`` ticks (or until within ``policy_reach``).

Where the next decision is made (``update_rule``): ``reach`` at the sub-goal (the straight
mover) or within ``policy_reach`` of it (the policy mover); ``congestion`` where the deployed
planner makes it (:mod:`zenav.planning.highlevel`): as soon as the robot is within the update
distance d_u of the sub-goal, d_u from the congestion of the scan where the robot is (0.5 m
among clutter, up to 2 m in the open), tested every ``update_check`` [m] of the straight
mover's way (from one such step on: a sub-goal already within d_u moves the robot that far)
and every tick of the policy mover's.

Reward (paper, eq. 1-4): +``arrival_reward`` when the goal is reached, ``step_reward`` per
sub-goal, ``progress_weight`` x the decrease of the goal distance, ``bad_reward`` for a
sub-goal whose point lies too near an obstacle or whose way is blocked. The distance is
the A* (grid Dijkstra) distance on ``reward_grid`` (``reward: astar``), the straight-line
distance (``euclid``) or none (``sparse``) -- the paper's ablation.

The goal is reached when the robot is within ``goal_tolerance`` or when the goal is within lidar
range and in clear line of sight on the LOMap: the deployed planner hands that last leg to the
low-level policy (DESIGN, "the last leg"), so the high-level episode ends there.
An episode that takes ``max_subgoals`` decisions is truncated.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from zenav.config import ROOT, load
from zenav.perception.core import (
    LoMapHistory,
    Perception,
    PerceptionOutput,
    finite_ranges,
    goal_in_sight,
    load_perception_config,
    sector_polar,
)
from zenav.planning.highlevel import TRAIL_PAD, goal_features, nearest_sector, trail_points
from zenav.planning.oracle import DistanceField, Grid, OracleConfig, load_oracle_config
from zenav.sim.robot import load_robot
from zenav.sim.world import FastWorld, load_sim_config
from zenav.worlds.procedural import generate, load_procedural_config
from zenav.worlds.scenario import Geometry, Scenario


@dataclass(frozen=True)
class HighLevelEnvConfig:
    """maps: size of the training map pool (seeds map_seed ..); eval_map_seed: first seed of
    the held-out maps. reward: astar | euclid | sparse. reward_grid: A* cell [m] (a whole
    number of oracle cells is not needed: the field is built on its own grid). rewards:
    arrival_reward, step_reward, progress_weight (mu), bad_reward. bad_clearance [m]: a
    sub-goal point nearer than robot radius + this to an obstacle is bad. goal_tolerance [m].
    max_subgoals. min_task_distance [m]. history: LOMaps per observation. goal_scale [m]:
    goal distance scaling of the observation. mover: straight | policy; policy_steps,
    policy_reach [m]: the low-level mover's budget per sub-goal. update_rule: reach |
    congestion (where the next decision is made, see the module's text); update_check [m]:
    the straight mover's spacing of those tests. lowlevel: policy name;
    lowlevel_model: its weights instead of those config/lowlevel.yaml names ("": those).
    input: lomap | lidar (the ablation: the raw scan instead of the LOMaps). trail: where the
    robot was at the episode's last this-many decisions, in the observation (0: none).
    path_cost: reward per metre between consecutive decision points, subtracted (an addition:
    0, the paper's reward; with mu's progress, which telescopes to the start's distance
    whatever the way, it makes the return count the metres driven)."""

    maps: int = 512
    map_seed: int = 0
    eval_map_seed: int = 2_000_000
    procedural: str = "config/worlds/procedural.yaml"
    perception: str = "config/perception.yaml"
    sim: str = "config/sim/default.yaml"
    reward: str = "astar"
    reward_grid: float = 0.2
    arrival_reward: float = 100.0
    step_reward: float = -1.0
    progress_weight: float = 1.0
    bad_reward: float = -20.0
    bad_clearance: float = 0.05
    goal_tolerance: float = 0.5
    max_subgoals: int = 30
    min_task_distance: float = 4.0
    history: int = 4
    goal_scale: float = 20.0
    mover: str = "straight"
    policy_steps: int = 120
    policy_reach: float = 0.5
    update_rule: str = "reach"
    update_check: float = 0.1
    lowlevel: str = "cpo"
    lowlevel_model: str = ""
    input: str = "lomap"
    trail: int = 0
    path_cost: float = 0.0

    def validate(self) -> None:
        if self.path_cost < 0:
            raise ValueError("path_cost must be >= 0")
        if self.reward not in ("astar", "euclid", "sparse"):
            raise ValueError(f"reward must be astar, euclid or sparse, not {self.reward!r}")
        if self.mover not in ("straight", "policy"):
            raise ValueError(f"mover must be straight or policy, not {self.mover!r}")
        if self.update_rule not in ("reach", "congestion"):
            raise ValueError(f"update_rule must be reach or congestion, not {self.update_rule!r}")
        if self.update_check <= 0:
            raise ValueError("update_check must be positive")
        if self.input not in ("lomap", "lidar"):
            raise ValueError(f"input must be lomap or lidar, not {self.input!r}")
        if self.maps < 1 or self.max_subgoals < 1 or self.reward_grid <= 0 or self.trail < 0:
            raise ValueError("maps, max_subgoals >= 1, reward_grid > 0 and trail >= 0")


def load_hl_env_config(path: str = "config/train/highlevel_env.yaml") -> HighLevelEnvConfig:
    return load(HighLevelEnvConfig, ROOT / path)


@dataclass
class MapData:
    scenario: Scenario
    geometry: Geometry
    grid: Grid


class HighLevelEnv(gym.Env):
    """The sub-goal selection env (Gymnasium API). Observation: a dict of ``lomaps``
    uint8[history, H, W], ``goal`` float32[3] (d / goal_scale clipped to 1, cos, sin) and
    ``mask`` int8[225] (plus ``scans`` float32[history, beams], ranges / range_max, for the
    raw-lidar ablation, and ``trail`` float32[trail, 2], the robot's positions at the last
    decisions in its frame, padded as :func:`~zenav.planning.highlevel.trail_points` pads);
    ``info["action_mask"]`` repeats the mask. Action: a sector index."""

    metadata = {"render_modes": []}  # noqa: RUF012 (gymnasium API)

    def __init__(self, cfg: HighLevelEnvConfig | None = None, evaluation: bool = False) -> None:
        self.cfg = cfg = cfg or load_hl_env_config()
        cfg.validate()
        self.pcfg = load_perception_config(cfg.perception)
        self.sim = load_sim_config(cfg.sim)
        self.robot = load_robot(self.sim.robot)
        self.perception = Perception(self.pcfg)
        self.polar = sector_polar(self.pcfg)
        self.proc = load_procedural_config(cfg.procedural)
        self.ocfg: OracleConfig = dataclasses.replace(
            load_oracle_config(), resolution=cfg.reward_grid, robot_radius=self.robot.radius
        )
        self.base = cfg.eval_map_seed if evaluation else cfg.map_seed
        self._maps: dict[int, MapData] = {}
        self.world: FastWorld | None = None
        self.history = LoMapHistory(cfg.history)
        n = self.pcfg.sectors
        H = self.pcfg.lomap_size
        self.action_space = gym.spaces.Discrete(n)
        self.observation_space = gym.spaces.Dict(
            {
                "lomaps": gym.spaces.Box(0, 2, (cfg.history, H, H), np.uint8),
                "goal": gym.spaces.Box(-1.0, 1.0, (3,), np.float32),
                "mask": gym.spaces.MultiBinary(n),
                **(
                    {"scans": gym.spaces.Box(0.0, 1.0, (cfg.history, self.pcfg.beams), np.float32)}
                    if cfg.input == "lidar"
                    else {}
                ),
                **(
                    {"trail": gym.spaces.Box(-TRAIL_PAD, TRAIL_PAD, (cfg.trail, 2), np.float32)}
                    if cfg.trail
                    else {}
                ),
            }
        )
        self.scan_history = LoMapHistory(cfg.history)
        self.scans = np.zeros((cfg.history, self.pcfg.beams), np.float32)
        self._low: Any = None
        self.map_index = 0
        self.goal = np.zeros(2)
        self.field: DistanceField | None = None
        self.count = 0
        self.out: PerceptionOutput | None = None
        self.lomaps = np.zeros((cfg.history, H, H), np.uint8)
        self.visited: list[tuple[float, float]] = []  # positions at decisions, newest first
        self._local_cfg: Any = None  # the local planner's config, loaded on first use

    # -- maps and distances --

    def map(self, k: int) -> MapData:
        if k not in self._maps:
            sc = generate(self.base + k, self.proc, self.robot.radius)
            self._maps[k] = MapData(sc, sc.geometry(), Grid(sc, self.ocfg))
        return self._maps[k]

    def distance(self, field: DistanceField | None, p: np.ndarray, goal: np.ndarray) -> float:
        if self.cfg.reward == "astar":
            assert field is not None
            return field.value(float(p[0]), float(p[1]))
        if self.cfg.reward == "euclid":
            return float(np.hypot(*(goal - p[:2])))
        return 0.0

    # -- observation --

    def _perceive(self) -> PerceptionOutput:
        assert self.world is not None
        return self.perception.process_lidar(self.world.scan(), self.robot)

    def goal_polar(self, pose: np.ndarray, goal: np.ndarray) -> tuple[float, float]:
        dx, dy = goal[0] - pose[0], goal[1] - pose[1]
        th = math.atan2(dy, dx) - pose[2]
        return math.hypot(dx, dy), (th + math.pi) % (2 * math.pi) - math.pi

    def goal_features(self, pose: np.ndarray, goal: np.ndarray) -> np.ndarray:
        return goal_features(*self.goal_polar(pose, goal), self.cfg.goal_scale)

    def reached(self, pose: np.ndarray, goal: np.ndarray, lomap: np.ndarray) -> bool:
        """Goal within tolerance, or within range in clear sight (the low level's last leg)."""
        d, th = self.goal_polar(pose, goal)
        if d < self.cfg.goal_tolerance:
            return True
        return goal_in_sight(lomap, d, th, self.pcfg)

    def _obs(self) -> dict[str, np.ndarray]:
        assert self.world is not None and self.out is not None
        obs = {
            "lomaps": self.lomaps.copy(),
            "goal": self.goal_features(self.world.pose, self.goal),
            "mask": self.out.mask.astype(np.int8),
        }
        if self.cfg.input == "lidar":
            obs["scans"] = self.scans.copy()
        if self.cfg.trail:
            obs["trail"] = trail_points(self.world.pose, self.visited, self.cfg.trail)
        return obs

    def _push(self) -> None:
        assert self.out is not None
        self.lomaps = self.history.push(self.out.lomap)
        if self.cfg.input == "lidar":
            scaled = finite_ranges(self.out.ranges, self.pcfg) / self.pcfg.range_max
            self.scans = self.scan_history.push(scaled.astype(np.float32))

    # -- gymnasium API --

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        rng = self.np_random
        for _ in range(100):
            k = (
                int(rng.integers(self.cfg.maps))
                if not options or "map" not in options
                else int(options["map"])
            )
            md = self.map(k)
            if self.world is None:
                self.world = FastWorld(md.scenario, self.sim, self.robot)
            elif self.world.scenario is not md.scenario:
                self.world.set_scenario(md.scenario)
            start, goal = self.world.reset(int(rng.integers(2**31)), peds=0)
            if np.hypot(*(goal - start[:2])) < self.cfg.min_task_distance:
                continue
            field = md.grid.distance_field(float(goal[0]), float(goal[1]))
            if not math.isfinite(field.value(float(start[0]), float(start[1]))):
                continue  # a goal the robot cannot reach (inside a trap's inflated mouth)
            self.out = self._perceive()
            if self.reached(self.world.pose, goal, self.out.lomap):
                continue  # no decision to make
            break
        else:
            raise RuntimeError("no solvable task drawn in 100 tries")
        self.map_index = k
        self.goal = np.asarray(goal, np.float64)
        self.field = field  # the oracle needs it whatever the reward
        self.count = 0
        self.visited = []
        self.history.reset()
        self.scan_history.reset()
        self._push()
        return self._obs(), {"action_mask": self.out.mask.copy()}

    def subgoal_point(self, action: int, pose: np.ndarray) -> np.ndarray:
        d, th = self.polar[int(action)]
        a = pose[2] + th
        return np.array([pose[0] + d * math.cos(a), pose[1] + d * math.sin(a)])

    def _move_straight(self, target: np.ndarray) -> bool:
        """Drive straight to ``target``, stopping before contact. Returns whether blocked."""
        assert self.world is not None
        w = self.world
        p0 = w.pose[:2].copy()
        L = float(np.hypot(*(target - p0)))
        heading = math.atan2(target[1] - p0[1], target[0] - p0[0]) if L > 1e-9 else w.pose[2]
        n = max(2, int(L / 0.05) + 1)
        pts = p0 + np.linspace(0.0, 1.0, n)[:, None] * (target - p0)
        clear = self.map(self.map_index).geometry.clearance(pts) >= self.robot.radius
        blocked = not clear.all()
        k = n - 1 if not blocked else max(0, int(np.argmin(clear)) - 1)
        w.pose[2] = heading
        if self.cfg.update_rule == "congestion":
            every = max(1, round(self.cfg.update_check * (n - 1) / L)) if L > 1e-9 else 1
            # the first point of the way where a decision is due, one test's way on at least
            # (the deployed robot drives a tick before the rule is tested again)
            for j in range(every, k, every):
                w.pose[:2] = pts[j]
                if L * (1.0 - j / (n - 1)) < self._update_distance():
                    return False
        w.pose[:2] = pts[k]
        return blocked

    def _update_distance(self) -> float:
        """The deployed update distance d_u [m] at the robot's pose (from this scan's
        congestion)."""
        assert self.world is not None
        rb = self.robot
        return self.perception.front(
            self.world.scan(),
            rb.lidar_angle_min,
            rb.lidar_increment,
            rb.lidar_range_min,
            rb.lidar_range_max,
        ).update_distance

    def _move_policy(self, target: np.ndarray) -> bool:
        from zenav.policy.lowlevel import LowLevelObs, subgoal_in_robot_frame

        assert self.world is not None
        w = self.world
        low = self._low_policy()
        low.reset()
        start_collisions = w.collisions
        for _ in range(self.cfg.policy_steps):
            x, y, yaw, v, om = w.odom()
            out = self._perceive()
            reach = (
                out.update_distance
                if self.cfg.update_rule == "congestion"
                else self.cfg.policy_reach
            )
            if math.hypot(target[0] - x, target[1] - y) < reach:
                break
            sub = subgoal_in_robot_frame((x, y, yaw), float(target[0]), float(target[1]))
            obs = LowLevelObs(out.ranges, out.pooled, out.points, v, om, sub, (x, y, yaw), w.time)
            w.step(*low.act(obs))
        return w.collisions > start_collisions

    def _low_policy(self) -> Any:
        if self._low is None:
            from zenav.policy.lowlevel import load_lowlevel_config, make_motion_policy, with_policy

            lcfg = with_policy(load_lowlevel_config(), self.cfg.lowlevel, self.cfg.lowlevel_model)
            self._low = make_motion_policy(lcfg, self.pcfg, self.robot)
        return self._low

    def step(self, action: int) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        assert self.world is not None and self.out is not None
        cfg = self.cfg
        w = self.world
        allowed = bool(self.out.mask[int(action)])
        before = w.pose.copy()
        d0 = self.distance(self.field, before, self.goal)
        target = self.subgoal_point(int(action), before)
        near = self.map(self.map_index).geometry.clearance(target[None])[0] < (
            self.robot.radius + cfg.bad_clearance
        )
        blocked = (
            self._move_policy(target) if cfg.mover == "policy" else self._move_straight(target)
        )
        self.count += 1
        self.visited.insert(0, (float(before[0]), float(before[1])))
        self.out = self._perceive()
        self._push()
        d1 = self.distance(self.field, w.pose, self.goal)
        bad = near or blocked or not allowed
        done = self.reached(w.pose, self.goal, self.out.lomap)
        r = (
            cfg.step_reward
            + (cfg.bad_reward if bad else 0.0)
            + (cfg.arrival_reward if done else 0.0)
        )
        if math.isfinite(d0) and math.isfinite(d1):
            r += cfg.progress_weight * (d0 - d1)
        r -= cfg.path_cost * float(np.hypot(*(w.pose[:2] - before[:2])))
        trunc = not done and self.count >= cfg.max_subgoals
        info = {
            "action_mask": self.out.mask.copy(),
            "bad": bad,
            "pose": w.pose.copy(),
            "success": done,
        }
        return self._obs(), float(r), bool(done), bool(trunc), info

    # -- reference policies --

    def local_action(self) -> int:
        """The mapless local planner's sector (:mod:`zenav.planning.local`, its shipped
        config) from this state: a demonstrator whose choice is a function of what the
        policy sees; -1 when it has none."""
        from zenav.planning.local import load_local_planner_config, local_sector

        assert self.world is not None and self.out is not None
        if self._local_cfg is None:
            self._local_cfg = load_local_planner_config()
        c = self._local_cfg
        pose = self.world.pose
        return local_sector(
            self.out.lomap,
            self.goal_polar(pose, self.goal),
            self.out.mask,
            self.polar,
            trail_points(pose, self.visited, c.trail),
            self.pcfg.lomap_resolution,
            c,
        )

    def oracle_action(self) -> int:
        """The allowed sector whose point has the smallest A* distance to the goal (the env
        check DESIGN asks for); -1 when no sector is allowed."""
        assert self.world is not None and self.out is not None and self.field is not None
        allowed = np.flatnonzero(self.out.mask)
        if len(allowed) == 0:
            return -1
        return nearest_sector(self.polar, allowed, self.world.pose, self.field.value)
