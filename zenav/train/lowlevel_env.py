"""Sub-goal reaching on the fast backend: the low-level policy's training env (Gymnasium).

N worlds step together (:class:`~zenav.sim.batch.BatchWorld`). Each env holds a map drawn from
a seeded pool: open arenas with clutter (config/worlds/arena.yaml) and procedural indoor maps
(config/worlds/procedural.yaml), with social-force pedestrians whose count follows a
curriculum set by the trainer (:meth:`SubgoalVecEnv.set_max_pedestrians`).

An episode is one sub-goal 1-6 m away (mostly in line of sight; in open arenas sometimes
behind clutter). Reaching it (within ``arrive_radius``) terminates the episode; the next one
usually continues from where the robot stands, at its current speed, like consecutive
sub-goals in deployment (``chain_p``), else the env starts afresh on a new map. Running out of
steps truncates. Collisions never end an episode; they are the cost signal: ``info["cost"]``
is 1 for every step the robot is in contact with anything and ``near_cost`` for a step with
something closer than ``near_distance`` to its surface (a denser signal than contact alone,
which comes in rare bursts). ``info["contact"]`` is the contact flag alone.

Reward (paper, eq. 9 with the high level's terms): arrival + per-step + progress toward the
sub-goal (Euclidean: a sub-goal is local); the weights are in config.

Observation: :mod:`zenav.policy.features` (the same code the deployed controller runs).
Action: float32[2] in [-1, 1] -> (v, w) by :func:`zenav.policy.features.to_command`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, cast

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv

from zenav.config import ROOT, load
from zenav.perception.core import PerceptionConfig, load_perception_config
from zenav.policy.features import (
    FeatureHistory,
    FeatureSpec,
    MoverHistory,
    MoverTest,
    frame_features,
    obstacles_batch,
    pool_batch,
    to_command,
)
from zenav.sim.batch import BatchWorld
from zenav.sim.robot import load_robot
from zenav.sim.world import load_sim_config
from zenav.worlds.procedural import ProceduralConfig, generate, load_procedural_config
from zenav.worlds.scenario import Geometry, Scenario


@dataclass(frozen=True)
class LowLevelEnvConfig:
    """Training env parameters (ranges are [min, max]).

    num_envs: worlds stepped together. maps: size of the map pool; map_seed: first map seed
    (evaluation uses ``eval_map_seed``, a disjoint range). indoor_p: share of procedural indoor
    maps (the rest are open arenas). subgoal_distance [m]. visible_p: chance a sub-goal must be
    in straight-line sight of the robot (always so on indoor maps). arrive_radius [m].
    max_steps: per sub-goal. chain_p: chance the next sub-goal continues from the robot's state.
    pedestrians: the curriculum's final range of counts; ped_speed [m/s]; ped_modes: scenario
    pedestrian modes drawn per episode. rewards: arrival, per step, per metre of progress.
    spawn_margin [m]: clearance of starts and sub-goals beyond the robot radius. near_start_p:
    chance a fresh start is placed close to an obstacle (clearance within ``near_start_band``
    [m] above the spawn clearance), the situations where a robot turning toward its sub-goal
    clips what stands beside it. near_distance [m], near_cost: a tick with an obstacle or
    pedestrian this close to the robot's surface (but no contact) costs ``near_cost``; contact
    costs ``contact_cost`` a tick, and the first tick of each contact ``onset_cost`` more (the
    evaluation counts contacts, not their length: a robot pinned for 200 ticks is one collision,
    yet per tick it outweighs twenty brief ones). ped_near_distance [m]: the same near cost for
    a pedestrian this close (a wider berth than for walls, which doors do not allow; 0: off).
    berth_movers_only: the berth applies only to a pedestrian whose place the observation flags
    as a mover's (a pooled sector it covers has its flag set; needs ``movers``), so that the
    policy can tell from its input where the wider berth costs: a person standing or walking
    away costs as a wall does.
    ped_cost_scale: a tick's cost is multiplied by this when a pedestrian is within
    near_distance of the robot's surface (touching it or nearly: 1 weighs walls and people
    alike). unyielding_p: share of fresh starts whose pedestrians do not see the robot (their
    social force ignores it; CrowdNav's "invisible robot"), so they never step aside and the
    policy must do all the avoiding: trained only among pedestrians who yield, a policy learns to
    drive at people and let them make room (0: all see it, as in every test scene). history:
    frames per observation (paper: 4). v_min [m/s]: the policy's lowest speed command.
    movers: each frame also carries the mover flag of each pooled sector, by ``mover_test``
    (the crowd switch's free-space test, from the scans alone; an addition to the paper).
    tight_p: chance a sub-goal in straight-line sight is drawn so that its line grazes an
    obstacle: somewhere along it the robot's surface comes within ``tight_band`` [m] of one,
    as the sub-goals that a mask's straight-line test passes through a narrow door or past a
    corner do (0: off, and no draw is made, so other recipes keep their random streams).
    """

    num_envs: int = 32
    maps: int = 256
    map_seed: int = 0
    eval_map_seed: int = 1_000_000
    indoor_p: float = 0.3
    arena: str = "config/worlds/arena.yaml"
    indoor: str = "config/worlds/procedural.yaml"
    sim: str = "config/sim/default.yaml"
    perception: str = "config/perception.yaml"
    subgoal_distance: tuple[float, float] = (1.0, 6.0)
    visible_p: float = 0.8
    arrive_radius: float = 0.4
    max_steps: int = 250
    chain_p: float = 0.7
    pedestrians: tuple[int, int] = (0, 20)
    ped_speed: tuple[float, float] = (0.3, 1.3)
    ped_modes: list[str] = field(default_factory=lambda: ["random", "cross"])
    arrival_reward: float = 10.0
    step_reward: float = -0.05
    progress_reward: float = 1.0
    spawn_margin: float = 0.15
    near_start_p: float = 0.25
    near_start_band: float = 0.3
    near_distance: float = 0.1
    near_cost: float = 0.2
    contact_cost: float = 1.0
    onset_cost: float = 0.0
    ped_near_distance: float = 0.0
    berth_movers_only: bool = False
    ped_cost_scale: float = 1.0
    unyielding_p: float = 0.0
    history: int = 4
    v_min: float = 0.0
    movers: bool = False
    mover_test: MoverTest = field(default_factory=MoverTest)
    tight_p: float = 0.0
    tight_band: float = 0.2

    def validate(self) -> None:
        if self.num_envs < 1 or self.maps < 1 or self.max_steps < 1 or self.history < 1:
            raise ValueError("num_envs, maps, max_steps and history must be >= 1")
        lo, hi = self.subgoal_distance
        if not 0 < lo <= hi:
            raise ValueError("subgoal_distance must be 0 < min <= max")
        if not 0 <= self.pedestrians[0] <= self.pedestrians[1]:
            raise ValueError("pedestrians must be 0 <= min <= max")
        if min(self.near_cost, self.contact_cost, self.onset_cost, self.ped_cost_scale) < 0:
            raise ValueError("near_cost, contact_cost, onset_cost, ped_cost_scale must be >= 0")
        if self.berth_movers_only and not (self.movers and self.ped_near_distance > 0):
            raise ValueError("berth_movers_only needs movers: true and ped_near_distance > 0")
        if not 0.0 <= self.unyielding_p <= 1.0:
            raise ValueError("unyielding_p must be in [0, 1]")
        if not 0.0 <= self.tight_p <= 1.0 or self.tight_band <= 0:
            raise ValueError("tight_p must be in [0, 1] and tight_band > 0")
        for m in self.ped_modes:
            if m not in ("random", "cross"):
                raise ValueError(f"ped_modes: {m!r} is not random or cross")


def load_env_config(path: str = "config/train/lowlevel_env.yaml") -> LowLevelEnvConfig:
    return load(LowLevelEnvConfig, ROOT / path)


def feature_spec(cfg: LowLevelEnvConfig, pcfg: PerceptionConfig, v_max: float, w_max: float):
    movers = cfg.mover_test if cfg.movers else None
    return FeatureSpec.make(pcfg, cfg.v_min, v_max, w_max, cfg.history, movers)


class MapPool:
    """Seeded maps, generated on first use: map k has seed ``base + k``; whether it is an
    arena or an indoor map is drawn from the same seed."""

    def __init__(self, cfg: LowLevelEnvConfig, base: int, robot_radius: float) -> None:
        self.cfg = cfg
        self.base = base
        self.radius = robot_radius
        self.arena: ProceduralConfig = load_procedural_config(cfg.arena)
        self.indoor: ProceduralConfig = load_procedural_config(cfg.indoor)
        self._cache: dict[int, tuple[Scenario, Geometry, bool]] = {}

    def get(self, k: int) -> tuple[Scenario, Geometry, bool]:
        if k not in self._cache:
            seed = self.base + k
            indoor = bool(np.random.default_rng(seed).uniform() < self.cfg.indoor_p)
            sc = generate(seed, self.indoor if indoor else self.arena, self.radius)
            self._cache[k] = (sc, sc.geometry(), indoor)
        return self._cache[k]


class SubgoalVecEnv(VectorEnv):
    """N sub-goal-reaching envs with same-step autoreset (``infos["final_obs"]`` holds the
    last observation of an episode that ended; ``infos["cost"]`` the per-step cost)."""

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP}  # noqa: RUF012 (gymnasium API)

    def __init__(
        self,
        cfg: LowLevelEnvConfig,
        seed: int = 0,
        evaluation: bool = False,
        num_envs: int | None = None,
        autoreset: bool = True,
        pool: MapPool | None = None,
    ) -> None:
        """``pool``: the maps, shared with an earlier env of the same config and split (maps
        are generated on first use, and a map's seed fixes it, so sharing saves only time)."""
        cfg.validate()
        self.cfg = cfg
        self.num_envs = num_envs or cfg.num_envs
        self.autoreset = autoreset
        self.sim = load_sim_config(cfg.sim)
        self.robot = load_robot(self.sim.robot)
        self.pcfg = load_perception_config(cfg.perception)
        if (self.robot.lidar_beams, self.robot.lidar_angle_min) != (
            self.pcfg.beams,
            self.pcfg.angle_min,
        ):
            raise ValueError("the training robot's lidar must have the policy's geometry")
        self.feature_spec = feature_spec(cfg, self.pcfg, self.robot.v_max, self.robot.w_max)
        self.world = BatchWorld(self.num_envs, self.sim, self.robot)
        base = cfg.eval_map_seed if evaluation else cfg.map_seed
        if pool is not None and (pool.cfg, pool.base, pool.radius) != (
            cfg,
            base,
            self.robot.radius,
        ):
            raise ValueError("a shared map pool must be of the same env config and split")
        self.pool = pool or MapPool(cfg, base, self.robot.radius)
        self.history = FeatureHistory(self.num_envs, self.feature_spec)
        test = self.feature_spec.mover_test
        self.movers = None if test is None else MoverHistory(self.num_envs, self.pcfg, test)
        self._flags = np.zeros((self.num_envs, self.feature_spec.sectors), bool)
        d = self.feature_spec.obs_dim
        self.single_observation_space = gym.spaces.Box(-1.0, 1.0, (d,), np.float32)
        self.single_action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.observation_space = gym.vector.utils.batch_space(
            self.single_observation_space, self.num_envs
        )
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, self.num_envs)
        n = self.num_envs
        self.subgoal = np.zeros((n, 2))
        self.prev_dist = np.zeros(n)
        self.steps = np.zeros(n, dtype=np.int64)
        self.map_index = np.zeros(n, dtype=np.int64)
        self.max_peds = cfg.pedestrians[1]
        self.ep_return = np.zeros(n)
        self.ep_cost = np.zeros(n)
        self.ep_contact = np.zeros(n)
        self._nearest = np.full(n, np.inf)
        self._was_contact = np.zeros(n, dtype=bool)
        self.rng = np.random.default_rng(seed)

    # -- curriculum ------------------------------------------------------------------------

    def set_max_pedestrians(self, k: int) -> None:
        """Episodes starting from now draw 0..k pedestrians (within the configured range)."""
        lo, hi = self.cfg.pedestrians
        self.max_peds = int(min(max(k, lo), hi))

    # -- episode starts --------------------------------------------------------------------

    def _free(self, geo: Geometry, bounds: np.ndarray, pts: np.ndarray, need: float) -> np.ndarray:
        inside = np.all((pts >= bounds[:2] + need) & (pts <= bounds[2:] - need), axis=1)
        ok = inside.copy()
        if inside.any():
            ok[inside] = geo.clearance(pts[inside]) >= need
        return ok

    def _grazes(self, clear: np.ndarray, length: float) -> bool:
        """Whether a line of ``length`` [m], whose clearance at evenly spaced points is
        ``clear``, brings the robot's surface within ``tight_band`` of an obstacle more than
        a robot diameter from either end."""
        r = self.robot.radius
        s = np.linspace(0.0, length, len(clear))
        inner = (s >= 2 * r) & (s <= length - 2 * r)
        return bool(inner.any() and clear[inner].min() <= r + self.cfg.tight_band)

    def _sample_subgoal(self, e: int, pose: np.ndarray) -> np.ndarray:
        """A free point 1-6 m from ``pose``, in straight-line sight unless drawn otherwise."""
        sc, geo, indoor = self.pool.get(int(self.map_index[e]))
        bounds = np.array(sc.bounds, np.float64)
        r = self.robot.radius
        need = r + self.cfg.spawn_margin
        visible = indoor or self.rng.uniform() < self.cfg.visible_p
        tight = visible and self.cfg.tight_p > 0 and self.rng.uniform() < self.cfg.tight_p
        lo, hi = self.cfg.subgoal_distance
        for attempt in range(200):
            scale = 1.0 if attempt < 100 else 0.5
            d = self.rng.uniform(lo * scale, hi * scale)
            a = self.rng.uniform(-math.pi, math.pi)
            p = pose[:2] + d * np.array([math.cos(a), math.sin(a)])
            if not self._free(geo, bounds, p[None], need)[0]:
                continue
            if visible:
                t = np.linspace(0.0, 1.0, max(2, int(d / r) + 1))[:, None]
                clear = geo.clearance(pose[None, :2] + t * (p - pose[:2])[None])
                if not (clear >= r).all():
                    continue
                # a grazing line if asked for (away from its ends, which may lie near
                # something anyway); none found in the first half: any line in sight
                if tight and attempt < 100 and not self._grazes(clear, d):
                    continue
            return p
        # a robot boxed in by clutter: any free point will do
        for _ in range(1000):
            p = self.rng.uniform(bounds[:2] + need, bounds[2:] - need)
            if self._free(geo, bounds, p[None], need)[0]:
                return p
        raise RuntimeError(f"map {self.map_index[e]}: no free sub-goal")

    def _start_fresh(self, e: int) -> None:
        """A new map, start pose, pedestrians and sub-goal for env ``e``."""
        cfg = self.cfg
        self._was_contact[e] = False
        k = int(self.rng.integers(cfg.maps))
        self.map_index[e] = k
        sc, geo, _ = self.pool.get(k)
        bounds = np.array(sc.bounds, np.float64)
        need = self.robot.radius + cfg.spawn_margin
        near = self.rng.uniform() < cfg.near_start_p
        for attempt in range(2000):
            p = self.rng.uniform(bounds[:2] + need, bounds[2:] - need)
            if not self._free(geo, bounds, p[None], need)[0]:
                continue
            if near and attempt < 1000 and geo.clearance(p[None])[0] > need + cfg.near_start_band:
                continue
            break
        else:
            raise RuntimeError(f"map {k}: no free start")
        start = np.array([p[0], p[1], self.rng.uniform(-math.pi, math.pi)])
        goal = self._sample_subgoal(e, start)
        peds = int(self.rng.integers(0, self.max_peds + 1))
        mode = cfg.ped_modes[int(self.rng.integers(len(cfg.ped_modes)))]
        speed = float(self.rng.uniform(*cfg.ped_speed))
        ped_cfg = dataclasses.replace(sc.pedestrians, count=peds, speed=speed, mode=cast(Any, mode))
        scp = dataclasses.replace(sc, pedestrians=ped_cfg)
        if cfg.unyielding_p > 0:  # no draw otherwise: the default keeps its random streams
            self.world.ped_sees_robot[e] = self.rng.uniform() >= cfg.unyielding_p
        self.world.set_scenario(e, scp)
        try:
            self.world.reset(e, int(self.rng.integers(2**31)), start=start, goal=goal)
        except RuntimeError:  # no room for crossing routes on this map: walk at random
            ped_cfg = dataclasses.replace(ped_cfg, mode="random")
            self.world.set_scenario(e, dataclasses.replace(sc, pedestrians=ped_cfg))
            self.world.reset(e, int(self.rng.integers(2**31)), start=start, goal=goal)
        self.subgoal[e] = goal
        self.steps[e] = 0
        if self.movers is not None:  # a new world: no earlier scans to compare with
            self.movers.restart(np.array([e]))

    def _next_subgoal(self, e: int) -> None:
        self.subgoal[e] = self._sample_subgoal(e, self.world.pose[e])
        self.steps[e] = 0

    # -- observations ----------------------------------------------------------------------

    def _polar(self) -> tuple[np.ndarray, np.ndarray]:
        pose = self.world.pose
        dx = self.subgoal[:, 0] - pose[:, 0]
        dy = self.subgoal[:, 1] - pose[:, 1]
        th = np.arctan2(dy, dx) - pose[:, 2]
        return np.hypot(dx, dy), (th + math.pi) % (2 * math.pi) - math.pi

    def _frames(self, advance: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """This tick's frames and sub-goal distances; ``advance``: the envs whose scan is new
        since the last call (their mover flags move on; the others' stand)."""
        scans = self.world.scans()
        if self.movers is not None and advance is not None and len(advance):
            self._flags[advance] = self.movers.update(
                advance, scans[advance], self.world.pose[advance]
            )
        pooled, bearings = pool_batch(scans, self.pcfg)
        self._nearest = pooled.min(axis=1)
        obst = obstacles_batch(pooled, bearings, self.pcfg.safe_distance)
        d, th = self._polar()
        tw = self.world.twist
        flags = self._flags if self.movers is not None else None
        spec = self.feature_spec
        return frame_features(pooled, obst, tw[:, 0], tw[:, 1], d, th, spec, flags), d

    def _cost(self) -> np.ndarray:
        """``contact_cost`` per tick in contact, plus ``onset_cost`` on its first tick;
        ``near_cost`` per tick with something within near_distance of the robot's surface (the
        lidar sits at the centre: range = clearance + radius), or a pedestrian within
        ``ped_near_distance``; all of it times ``ped_cost_scale`` with a pedestrian within
        near_distance (the sim's truth: a cost, never an input)."""
        cfg = self.cfg
        near = self._nearest <= self.robot.radius + cfg.near_distance
        # the pedestrians' gaps only when a pedestrian term is on (this runs every tick)
        ped_terms = cfg.ped_near_distance > 0 or cfg.ped_cost_scale != 1.0
        ped_gap = None
        if ped_terms:
            dx, dy, d = self._ped_offsets()
            gaps = self._ped_gaps(d)
            ped_gap = gaps.min(axis=1, initial=np.inf)
            if cfg.ped_near_distance > 0:
                berth = gaps <= cfg.ped_near_distance
                if cfg.berth_movers_only:
                    berth &= self._flagged_peds(dx, dy, d)
                near |= berth.any(axis=1)
        contact = self.world.in_collision
        onset = contact & ~self._was_contact
        self._was_contact = contact.copy()
        cost = np.where(contact, cfg.contact_cost, np.where(near, cfg.near_cost, 0.0))
        cost += np.where(onset, cfg.onset_cost, 0.0)
        if ped_gap is not None:
            cost *= np.where(ped_gap <= cfg.near_distance, cfg.ped_cost_scale, 1.0)
        return cost

    def _ped_offsets(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """float[N, P] each: every pedestrian's offset (dx, dy) from the robot and its centre
        distance [m] (unused slots included)."""
        w = self.world
        dx = w.ped_pos[..., 0] - w.pose[:, None, 0]
        dy = w.ped_pos[..., 1] - w.pose[:, None, 1]
        return dx, dy, np.hypot(dx, dy)

    def _ped_gaps(self, d: np.ndarray) -> np.ndarray:
        """float[N, P]: the gap between the robot's and each pedestrian's surface [m], from
        their centre distances ``d`` (inf for the unused slots)."""
        w = self.world
        valid = np.arange(d.shape[1])[None, :] < w.npeds[:, None]
        return np.where(valid, d - self.robot.radius - w.ped_r[:, None], np.inf)

    def _flagged_peds(self, dx: np.ndarray, dy: np.ndarray, d: np.ndarray) -> np.ndarray:
        """bool[N, P]: the pedestrians (offsets and distances from :meth:`_ped_offsets`) that
        cover, by their bearing and angular size from the robot, a pooled sector whose mover
        flag is set in this tick's frame."""
        w, p = self.world, self.pcfg
        bearing = np.arctan2(dy, dx) - w.pose[:, None, 2]
        half = np.arcsin(np.clip(w.ped_r[:, None] / np.maximum(d, 1e-9), 0.0, 1.0))
        width = p.increment * p.pool
        centres = p.angle_min + width * (np.arange(self._flags.shape[1]) + 0.5)
        off = (centres[None, None, :] - bearing[..., None] + math.pi) % (2 * math.pi) - math.pi
        covers = np.abs(off) <= half[..., None] + width / 2
        return (covers & self._flags[:, None, :]).any(axis=2)

    # -- gymnasium API ---------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        for e in range(self.num_envs):
            self._start_fresh(e)
        every = np.arange(self.num_envs)
        frames, d = self._frames(every)
        self.history.fill(every, frames)
        self.prev_dist = d
        self.ep_return[:] = 0
        self.ep_cost[:] = 0
        self.ep_contact[:] = 0
        return self.history.obs(), {}

    def commands(self, actions: np.ndarray) -> np.ndarray:
        rb = self.robot
        return to_command(actions, self.cfg.v_min, rb.v_max, rb.w_max)

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        cfg = self.cfg
        self.world.step(self.commands(actions))
        self.steps += 1
        frames, d = self._frames(np.arange(self.num_envs))
        cost = self._cost()
        arrived = d < cfg.arrive_radius
        reward = (
            cfg.progress_reward * (self.prev_dist - d)
            + cfg.step_reward
            + cfg.arrival_reward * arrived
        )
        truncated = ~arrived & (self.steps >= cfg.max_steps)
        self.history.push(frames)
        obs = self.history.obs()
        self.ep_return += reward
        self.ep_cost += cost
        self.ep_contact += self.world.in_collision
        infos: dict[str, Any] = {
            "cost": cost,
            "contact": self.world.in_collision.copy(),
            "arrived": arrived.copy(),
        }
        done = arrived | truncated
        self.prev_dist = d
        if done.any():
            idx = np.flatnonzero(done)
            infos["final_obs"] = obs[idx].copy()
            infos["done_index"] = idx
            infos["episode_return"] = self.ep_return[idx].copy()
            infos["episode_cost"] = self.ep_cost[idx].copy()
            infos["episode_contact"] = self.ep_contact[idx].copy()
            infos["episode_length"] = self.steps[idx].copy()
            self.ep_return[idx] = 0
            self.ep_cost[idx] = 0
            self.ep_contact[idx] = 0
            if self.autoreset:
                fresh = []
                for e in idx:
                    if arrived[e] and self.rng.uniform() < cfg.chain_p:
                        self._next_subgoal(int(e))
                    else:
                        self._start_fresh(int(e))
                        fresh.append(int(e))
                frames, d = self._frames(np.array(fresh, np.int64))
                if fresh:
                    self.history.fill(np.array(fresh), frames[fresh])
                # a continued episode keeps its history; its newest frame gets the new sub-goal
                self.history.buf[idx, 0] = frames[idx]
                self.prev_dist[idx] = d[idx]
                obs = self.history.obs()
        return obs, reward.astype(np.float32), arrived, truncated, infos


class SubgoalEnv(gym.Env):
    """One sub-goal-reaching env (Gymnasium API, no autoreset): for the env checker, tests and
    people. ``info["cost"]`` is the step's collision cost."""

    metadata = {"render_modes": []}  # noqa: RUF012 (gymnasium API)

    def __init__(self, cfg: LowLevelEnvConfig | None = None, evaluation: bool = False) -> None:
        self.vec = SubgoalVecEnv(
            cfg or load_env_config(), evaluation=evaluation, num_envs=1, autoreset=False
        )
        self.observation_space = self.vec.single_observation_space
        self.action_space = self.vec.single_action_space

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        if seed is None:
            seed = int(self.np_random.integers(2**31))
        obs, _ = self.vec.reset(seed=seed)
        return obs[0], {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        obs, r, term, trunc, info = self.vec.step(np.asarray(action, np.float32)[None])
        return (
            obs[0],
            float(r[0]),
            bool(term[0]),
            bool(trunc[0]),
            {"cost": float(info["cost"][0])},
        )
