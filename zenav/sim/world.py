"""The ``World`` interface shared by both simulators, and the fast (numba) backend.

``World`` holds one episode: the robot (pose, twist, collision events) and social-force
pedestrians. The backends differ only in how they see the geometry: the fast backend casts rays
and measures clearance with numba kernels; :mod:`zenav.sim.pybullet_world` asks PyBullet. The
kinematics, pedestrians, collision response and bookkeeping are this module's, used by both.

Step order (one control period ``dt``):
  1. the command is limited (speed, acceleration) and integrated to a candidate pose;
  2. if the candidate overlaps an obstacle or pedestrian the robot advances only to the point of
     contact (it cannot pass through anything), keeps the rotation, and its speed is zeroed;
  3. pedestrians advance (the robot repels them);
  4. ``in_collision`` = the move was refused or a pedestrian now overlaps the robot; a collision
     *event* is counted when contact begins. Collisions never end the episode.
"""

from __future__ import annotations

import abc
import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from zenav.config import ROOT, load
from zenav.sim import kernels
from zenav.sim.motion import integrate, limit_twist, wrap
from zenav.sim.robot import RobotProfile, load_robot
from zenav.worlds.scenario import Geometry, Scenario, sample_task


@dataclass(frozen=True)
class PedestrianParams:
    """Social force model parameters (Helbing & Molnar 1995 values unless noted).

    tau: relaxation time [s]; V0 [m^2/s^2], sigma [m]: pedestrian repulsion potential;
    delta_t: step of the other's motion in the elliptical potential [s];
    U0 [m^2/s^2], R [m]: wall repulsion; phi: half field of view [rad]; c_fov: weight of forces
    from outside it; v_max_factor: speed cap as a multiple of the desired speed;
    goal_tol: waypoint reached within this [m]; robot_scale: robot repulsion relative to a
    pedestrian's; substeps: integration substeps per sim step;
    spawn_clearance: extra clearance of spawn points from obstacles [m];
    robot_keepout: no pedestrian spawns this close to the robot's start or goal [m];
    random_waypoints: waypoints of a random-goal route; sight_draws: the candidates drawn per
    waypoint for a scenario whose random loops run in sight (``Pedestrians.in_sight``,
    :func:`in_sight`); ped_cutoff, wall_cutoff: interactions beyond these
    distances are ignored [m]; robot_wall_scale: pedestrians also keep away from the robot as
    from an obstacle (exponential in the gap, U0 and R scaled by this; 0 = off);
    cross_half_length: half length of a crossing route [m] (min, max).
    """

    tau: float = 0.5
    V0: float = 2.1
    sigma: float = 0.3
    delta_t: float = 2.0
    U0: float = 10.0
    R: float = 0.2
    phi: float = 1.7453292519943295
    c_fov: float = 0.5
    v_max_factor: float = 1.3
    goal_tol: float = 0.5
    robot_scale: float = 1.0
    substeps: int = 2
    spawn_clearance: float = 0.1
    robot_keepout: float = 1.0
    random_waypoints: int = 16
    sight_draws: int = 3
    ped_cutoff: float = 3.0
    wall_cutoff: float = 2.0
    robot_wall_scale: float = 1.0
    cross_half_length: tuple[float, float] = (3.0, 6.0)

    def as_array(self) -> np.ndarray:
        return np.array(
            [
                self.tau,
                self.V0,
                self.sigma,
                self.delta_t,
                self.U0,
                self.R,
                self.phi,
                self.c_fov,
                self.v_max_factor,
                self.goal_tol,
                self.robot_scale,
                float(self.substeps),
                self.ped_cutoff,
                self.wall_cutoff,
                self.robot_wall_scale,
            ],
            dtype=np.float64,
        )


@dataclass(frozen=True)
class SimConfig:
    """Simulation parameters shared by both backends.

    dt: control / sim step [s]. robot: robot profile name (config/robots).
    lidar_noise_std: Gaussian range noise [m] (0 = off); lidar_dropout: probability a beam reads
    NaN (0 = off). spawn_margin: extra clearance of sampled starts and goals [m].
    max_pedestrians: capacity of the batched backend.
    """

    dt: float = 0.1
    robot: str = "sim"
    lidar_noise_std: float = 0.0
    lidar_dropout: float = 0.0
    spawn_margin: float = 0.1
    max_pedestrians: int = 32
    pedestrians: PedestrianParams = field(default_factory=PedestrianParams)

    def validate(self) -> None:
        if self.dt <= 0 or self.lidar_noise_std < 0 or not 0 <= self.lidar_dropout < 1:
            raise ValueError("need dt > 0, lidar_noise_std >= 0 and 0 <= lidar_dropout < 1")
        if self.pedestrians.sight_draws < 1:
            raise ValueError("pedestrians.sight_draws must be >= 1")


def load_sim_config(path: str = "config/sim/default.yaml") -> SimConfig:
    return load(SimConfig, ROOT / path if not path.startswith("/") else path)


def with_lidar_noise(cfg: SimConfig, std: float | None) -> SimConfig:
    """``cfg`` with its lidar range noise set to ``std`` [m] (unchanged when None)."""
    if std is None:
        return cfg
    out = dataclasses.replace(cfg, lidar_noise_std=float(std))
    out.validate()
    return out


@dataclass
class PedestrianState:
    """Pedestrians of one env. pos, vel float64[P, 2]; v0 float64[P] desired speed [m/s];
    routes float64[P, W, 2] waypoint loops, route_len int64[P], route_idx int64[P]."""

    pos: np.ndarray
    vel: np.ndarray
    v0: np.ndarray
    routes: np.ndarray
    route_len: np.ndarray
    route_idx: np.ndarray
    radius: float

    @property
    def count(self) -> int:
        return len(self.pos)

    def copy(self) -> PedestrianState:
        return PedestrianState(
            np.copy(self.pos),
            np.copy(self.vel),
            np.copy(self.v0),
            np.copy(self.routes),
            np.copy(self.route_len),
            np.copy(self.route_idx),
            self.radius,
        )


def _free_points(
    rng: np.random.Generator,
    geo: Geometry,
    region: np.ndarray,
    need: float,
    avoid: np.ndarray,
    keepout: float,
    k: int,
) -> np.ndarray:
    """float[k, 2]: the first ``k`` of ``rng``'s uniform draws over ``region`` that lie ``need``
    from every obstacle and ``keepout`` from every point of ``avoid``; 512 rejections in a row
    are an error.

    Candidates are drawn and tested in blocks; then the generator is rewound and advanced by
    exactly the draws a one-at-a-time search would have made, so the same seed gives the same
    points, and leaves the generator in the same state, either way."""
    give_up = 512
    block = max(64, 2 * k)
    state = rng.bit_generator.state
    out: list[np.ndarray] = []
    start = 0  # index of this block's first candidate in the stream
    end = 0  # one past the last accepted candidate
    while len(out) < k:
        p = rng.uniform(region[:2], region[2:], size=(block, 2))
        ok = geo.clearance(p) >= need
        far = np.hypot(p[:, None, 0] - avoid[None, :, 0], p[:, None, 1] - avoid[None, :, 1])
        ok &= (far >= keepout).all(1)
        for j in np.flatnonzero(ok)[: k - len(out)]:
            if start + j - end >= give_up:
                break
            out.append(p[j])
            end = start + int(j) + 1
        start += block
        if len(out) < k and start - end >= give_up:
            raise RuntimeError("no free point for a pedestrian")
    rng.bit_generator.state = state
    rng.uniform(region[:2], region[2:], size=(end, 2))
    return np.array(out)


def in_sight(geo: Geometry, a: np.ndarray, b: np.ndarray, r: float) -> np.ndarray:
    """bool[k]: whether a pedestrian of radius ``r`` [m] walks straight from each of ``a``
    float[k, 2] to the matching one of ``b`` float[k, 2] touching no wall, box or cylinder
    (:func:`~zenav.sim.kernels.segment_clear`, sampled every ``r``, the oracle's line of
    sight)."""
    a = np.ascontiguousarray(a, np.float64).reshape(-1, 2)
    b = np.ascontiguousarray(b, np.float64).reshape(-1, 2)
    return kernels.segments_clear(a, b, r, r, geo.segments, geo.circles)


def _sighted_loops(
    rng: np.random.Generator,
    geo: Geometry,
    region: np.ndarray,
    need: float,
    r: float,
    avoid: np.ndarray,
    keepout: float,
    count: int,
    waypoints: int,
    draws: int,
) -> np.ndarray:
    """float[count, 2 waypoints + 1, 2]: each pedestrian's start, then a loop of waypoints
    whose every leg is open (:func:`in_sight`, for radius ``r``): a chain of free points,
    each the first of the pedestrian's own ``draws`` x waypoints candidates (drawn as
    :func:`_free_points` draws them) in sight of the one before, walked out and back. Where
    none is left in sight, the chain steps back to the point before that."""
    per = draws * waypoints
    if not count:
        return np.zeros((0, 2 * waypoints + 1, 2))
    pts = _free_points(rng, geo, region, need, avoid, keepout, count * (per + 1))
    starts, pool = pts[:count], pts[count:].reshape(count, per, 2)
    chain = np.empty((count, waypoints + 1, 2))
    chain[:, 0] = starts
    at = np.zeros(count, np.int64)  # each pedestrian's next candidate
    rows = np.arange(count)
    step = np.arange(draws)  # candidates tested at once (the first in sight is taken)
    for j in range(1, waypoints + 1):
        chain[:, j] = chain[:, max(j - 2, 0)]
        todo = rows
        while True:
            todo = todo[at[todo] < per]  # those with candidates left
            if not len(todo):
                break
            idx = np.minimum(at[todo, None] + step, per - 1)  # [todo, draws]
            src = np.repeat(chain[todo, j - 1], draws, axis=0)
            ok = in_sight(geo, src, pool[todo[:, None], idx].reshape(-1, 2), r)
            ok = ok.reshape(len(todo), draws) & (at[todo, None] + step < per)
            found = ok.any(axis=1)
            first = ok.argmax(axis=1)
            hit = todo[found]
            chain[hit, j] = pool[hit, idx[found, first[found]]]
            at[todo] += np.where(found, first + 1, draws)
            todo = todo[~found]
    # out along the chain and back: c0, c1 .. cW, cW-1 .. c0 (the route wraps from c0 to c1)
    return np.concatenate([chain, chain[:, -2::-1]], axis=1)


def _crossing(
    rng: np.random.Generator,
    start: np.ndarray,
    d: np.ndarray,
    n: np.ndarray,
    half_length: tuple[float, float],
    bounds: np.ndarray,
    need: float,
    geo: Geometry,
) -> tuple[np.ndarray, np.ndarray] | None:
    """A crossing route (a, b) of the line ``start`` + t ``d`` along its normal ``n``: the
    first of 500 drawn (centre at t in [0.2, 0.8], half length in ``half_length``, direction
    by a coin) whose ends lie in ``bounds`` and ``need`` from every obstacle; None if none does.

    Each attempt draws three uniforms, as ``rng.uniform(0.2, 0.8)``,
    ``rng.uniform(*half_length)`` and ``rng.uniform()`` one after another would (low + range *
    u); attempts are drawn and tested in blocks, then the generator is rewound and advanced by
    exactly the attempts made, so the same seed gives the same route either way."""
    attempts, block = 500, 64
    lo, hi = half_length
    state = rng.bit_generator.state
    done = 0
    while done < attempts:
        u = rng.random((min(block, attempts - done), 3))
        c = start[None] + (0.2 + (0.8 - 0.2) * u[:, :1]) * d[None]
        h = lo + (hi - lo) * u[:, 1:2]
        a, b = c + n[None] * h, c - n[None] * h
        flip = u[:, 2] < 0.5
        a[flip], b[flip] = b[flip], a[flip].copy()
        ends = np.stack([a, b], axis=1)  # [k, 2, 2]
        ok = np.all((ends >= bounds[:2] + need) & (ends <= bounds[2:] - need), axis=(1, 2))
        if ok.any():
            ok[ok] = (geo.clearance(ends[ok].reshape(-1, 2)).reshape(-1, 2) >= need).all(1)
        if ok.any():
            j = int(np.argmax(ok))
            rng.bit_generator.state = state
            rng.random((done + j + 1, 3))
            return a[j], b[j]
        done += len(u)
    return None


def _shifted_crossing(
    c: np.ndarray, n: np.ndarray, h: float, bounds: np.ndarray, need: float, geo: Geometry
) -> tuple[np.ndarray, np.ndarray]:
    for shift in sorted(np.arange(-h + 0.25, h - 0.24, 0.25), key=abs):
        a, b = c + n * (h + shift), c - n * (h - shift)
        pts = np.array([a, b])
        inside = np.all((pts >= bounds[:2] + need) & (pts <= bounds[2:] - need))
        if inside and np.all(geo.clearance(pts) >= need):
            return a, b
    raise RuntimeError("no crossing route fits the scenario")


def init_pedestrians(
    sc: Scenario,
    geo: Geometry,
    rng: np.random.Generator,
    start: np.ndarray,
    goal: np.ndarray,
    count: int,
    speed: float,
    params: PedestrianParams,
) -> PedestrianState:
    """Place ``count`` pedestrians and give each a waypoint loop, per the scenario's mode."""
    pc = sc.pedestrians
    r = pc.radius
    need = r + params.spawn_clearance
    avoid = np.array([start[:2], goal[:2]])
    bounds = np.array(sc.bounds, dtype=np.float64)
    routes_l: list[np.ndarray] = []
    starts: list[np.ndarray] = []
    if pc.mode == "random" and pc.in_sight:
        loops = _sighted_loops(
            rng,
            geo,
            bounds,
            need,
            r,
            avoid,
            params.robot_keepout,
            count,
            params.random_waypoints,
            params.sight_draws,
        )
    elif pc.mode == "random":  # random loops draw nothing else: every pedestrian's points at once
        w = params.random_waypoints + 1
        loops = _free_points(rng, geo, bounds, need, avoid, params.robot_keepout, count * w)
        loops = loops.reshape(count, w, 2)
    for i in range(count):
        if pc.mode == "routes":
            base = np.array(pc.routes[i % len(pc.routes)], dtype=np.float64)
            loop = np.concatenate([base, base[-2:0:-1]]) if len(base) > 2 else base
            k = int(rng.integers(len(base) - 1))
            u = rng.uniform()
            p0 = base[k] + u * (base[k + 1] - base[k])
            routes_l.append(np.roll(loop, -(k + 1), axis=0))
            starts.append(p0)
        elif pc.mode == "cross":
            d = goal[:2] - start[:2]
            L = float(np.hypot(*d))
            n = np.array([-d[1], d[0]]) / max(L, 1e-9)
            ab = _crossing(rng, start[:2], d, n, params.cross_half_length, bounds, need, geo)
            if ab is None:
                # The start-goal line runs along the boundary: no centred crossing fits.
                # Slide a shortest crossing along its own direction until it fits; it still
                # crosses the line while the shift is below its half length.
                ab = _shifted_crossing(
                    start[:2] + 0.5 * d, n, params.cross_half_length[0], bounds, need, geo
                )
            a, b = ab
            u = rng.uniform()
            starts.append(a + u * (b - a))
            routes_l.append(np.array([b, a]))
        else:
            starts.append(loops[i, 0])
            routes_l.append(loops[i, 1:])
    W = max([len(x) for x in routes_l], default=1)
    routes = np.zeros((count, W, 2))
    lens = np.zeros(count, dtype=np.int64)
    for i, rt in enumerate(routes_l):
        routes[i, : len(rt)] = rt
        lens[i] = len(rt)
    pos = np.array(starts, dtype=np.float64).reshape(count, 2)
    return PedestrianState(
        pos=pos,
        vel=np.zeros((count, 2)),
        v0=np.full(count, float(speed)),
        routes=routes,
        route_len=lens,
        route_idx=np.zeros(count, dtype=np.int64),
        radius=float(r),
    )


@dataclass(frozen=True)
class Truth:
    """Ground truth of one tick: pose (x, y, yaw), pedestrians float32[P, 4] (x, y, vx, vy),
    whether the robot is in contact, and the count of collision events so far."""

    x: float
    y: float
    yaw: float
    pedestrians: np.ndarray
    in_collision: bool
    collisions: int


class World(abc.ABC):
    """One simulated episode. Backends implement :meth:`_cast` and :meth:`_clearance`."""

    backend = ""

    def __init__(
        self, scenario: Scenario, config: SimConfig | None = None, robot: RobotProfile | None = None
    ) -> None:
        self.config = config or SimConfig()
        self.robot = robot or load_robot(self.config.robot)
        self.scenario = scenario
        self.geometry = scenario.geometry()
        self._ped_params = self.config.pedestrians.as_array()
        self.pose = np.zeros(3)
        self.twist = np.zeros(2)
        self.peds = init_pedestrians(
            scenario,
            self.geometry,
            np.random.default_rng(0),
            np.zeros(3),
            np.zeros(2),
            0,
            0.0,
            self.config.pedestrians,
        )
        self.time = 0.0
        self.seq = 0
        self.collisions = 0
        self.in_collision = False
        self.start = np.zeros(3)
        self.goal = np.zeros(2)
        self._noise_rng = np.random.default_rng(0)
        self._load_geometry()

    def _load_geometry(self) -> None:
        """Backend hook: the scenario's geometry changed."""

    def set_scenario(self, scenario: Scenario) -> None:
        """Switch to another scenario (takes effect now; call :meth:`reset` next)."""
        self.scenario = scenario
        self.geometry = scenario.geometry()
        self._load_geometry()

    def reset(
        self,
        seed: int,
        task: int | None = None,
        peds: int | None = None,
        ped_speed: float | None = None,
        start: np.ndarray | None = None,
        goal: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Start an episode: the task (given, indexed, or drawn with ``seed``), pedestrians drawn
        with ``seed``. Returns (start pose (x, y, yaw), goal (x, y))."""
        rng = np.random.default_rng(seed)
        if start is None or goal is None:
            start, goal = sample_task(
                self.scenario, rng, self.robot.radius, self.config.spawn_margin, task
            )
        self.start = np.asarray(start, dtype=np.float64).copy()
        self.goal = np.asarray(goal, dtype=np.float64).copy()
        pc = self.scenario.pedestrians
        count = pc.count if peds is None else peds
        speed = pc.speed if ped_speed is None else ped_speed
        self.peds = init_pedestrians(
            self.scenario,
            self.geometry,
            rng,
            self.start,
            self.goal,
            count,
            speed,
            self.config.pedestrians,
        )
        self._noise_rng = np.random.default_rng([seed, 1])
        self.pose = self.start.copy()
        self.pose[2] = float(wrap(self.pose[2]))
        self.twist = np.zeros(2)
        self.time = 0.0
        self.seq = 0
        self.collisions = 0
        self.in_collision = False
        self._sync_pedestrians()
        return self.start.copy(), self.goal.copy()

    def _sync_pedestrians(self) -> None:
        """Backend hook: pedestrian positions changed."""

    def step(self, v_cmd: float, w_cmd: float) -> None:
        """Advance one control period with the command (v [m/s], w [rad/s])."""
        dt = self.config.dt
        v, w = limit_twist(
            self.robot, float(self.twist[0]), float(self.twist[1]), float(v_cmd), float(w_cmd), dt
        )
        x, y, yaw = integrate(
            float(self.pose[0]), float(self.pose[1]), float(self.pose[2]), v, w, dt
        )
        static_c, ped_c = self._clearance(x, y)
        r = self.robot.radius
        blocked = min(static_c, ped_c) < r
        if blocked:
            # advance only to the point of contact (bisection on the translated fraction)
            x0, y0 = float(self.pose[0]), float(self.pose[1])
            lo, hi = 0.0, 1.0
            for _ in range(kernels.CONTACT_BISECTIONS):
                mid = 0.5 * (lo + hi)
                if min(self._clearance(x0 + mid * (x - x0), y0 + mid * (y - y0))) >= r:
                    lo = mid
                else:
                    hi = mid
            x, y, v = x0 + lo * (x - x0), y0 + lo * (y - y0), 0.0
        self.pose[:] = (x, y, yaw)
        self.twist[:] = (v, w)
        if self.peds.count:
            robot = np.array([x, y, v * math.cos(yaw), v * math.sin(yaw), self.robot.radius])
            p = self.peds
            kernels.social_force_step(
                p.pos,
                p.vel,
                p.v0,
                p.routes,
                p.route_len,
                p.route_idx,
                p.radius,
                self.geometry.segments,
                len(self.geometry.segments),
                self.geometry.circles,
                len(self.geometry.circles),
                robot,
                dt,
                self._ped_params,
            )
            self._sync_pedestrians()
        overlap = self.peds.count > 0 and bool(
            np.min(np.hypot(*(self.peds.pos - self.pose[:2]).T))
            < self.robot.radius + self.peds.radius
        )
        now = blocked or overlap
        if now and not self.in_collision:
            self.collisions += 1
        self.in_collision = now
        self.time += dt
        self.seq += 1

    def scan(self) -> np.ndarray:
        """float32[n] ranges [m] of the robot's lidar (inf beyond range, NaN for dropped beams)."""
        r = self._cast(self.pose)
        cfg = self.config
        if cfg.lidar_noise_std > 0:
            finite = np.isfinite(r)
            r[finite] = np.clip(
                r[finite] + self._noise_rng.normal(0, cfg.lidar_noise_std, finite.sum()),
                self.robot.lidar_range_min,
                self.robot.lidar_range_max,
            )
        if cfg.lidar_dropout > 0:
            r[self._noise_rng.uniform(size=r.shape) < cfg.lidar_dropout] = np.nan
        return r

    def odom(self) -> tuple[float, float, float, float, float]:
        """(x, y, yaw, v, w) in the odom frame (= world frame in simulation)."""
        return (
            float(self.pose[0]),
            float(self.pose[1]),
            float(self.pose[2]),
            float(self.twist[0]),
            float(self.twist[1]),
        )

    def truth(self) -> Truth:
        p = self.peds
        peds = (
            np.concatenate([p.pos, p.vel], axis=1).astype(np.float32)
            if p.count
            else np.zeros((0, 4), np.float32)
        )
        return Truth(
            float(self.pose[0]),
            float(self.pose[1]),
            float(self.pose[2]),
            peds,
            self.in_collision,
            self.collisions,
        )

    def close(self) -> None:
        """Release backend resources."""

    @abc.abstractmethod
    def _cast(self, pose: np.ndarray) -> np.ndarray:
        """float32[n] noiseless ranges from ``pose``."""

    @abc.abstractmethod
    def _clearance(self, x: float, y: float) -> tuple[float, float]:
        """Distance from (x, y) to the nearest static surface and pedestrian surface [m]."""


def cast_lidar(
    robot: RobotProfile, geo: Geometry, pose: np.ndarray, peds: np.ndarray, ped_radius: float
) -> np.ndarray:
    """float32[n] ranges of ``robot``'s lidar at ``pose`` (x, y, yaw) over the geometry and the
    pedestrians float[P, >=2] (the fast backend's ray caster)."""
    out = np.empty(robot.lidar_beams, dtype=np.float32)
    kernels.cast_scan(
        float(pose[0]),
        float(pose[1]),
        float(pose[2]),
        robot.lidar_angle_min,
        robot.lidar_increment,
        robot.lidar_range_min,
        robot.lidar_range_max,
        geo.segments,
        len(geo.segments),
        geo.circles,
        len(geo.circles),
        peds,
        len(peds),
        ped_radius,
        out,
    )
    return out


class FastWorld(World):
    """The fast backend: numba ray casting and clearance over the scenario's geometry."""

    backend = "fast"

    def _cast(self, pose: np.ndarray) -> np.ndarray:
        return cast_lidar(self.robot, self.geometry, pose, self.peds.pos, self.peds.radius)

    def _clearance(self, x: float, y: float) -> tuple[float, float]:
        g = self.geometry
        return kernels.clearance(
            x,
            y,
            g.segments,
            len(g.segments),
            g.circles,
            len(g.circles),
            self.peds.pos,
            self.peds.count,
            self.peds.radius,
        )


def make_world(
    backend: str,
    scenario: Scenario,
    config: SimConfig | None = None,
    robot: RobotProfile | None = None,
) -> World:
    """A world of the named backend ("fast" or "pybullet")."""
    if backend == "fast":
        return FastWorld(scenario, config, robot)
    if backend == "pybullet":
        from zenav.sim.pybullet_world import PyBulletWorld

        return PyBulletWorld(scenario, config, robot)
    raise ValueError(f"unknown backend {backend!r} (fast or pybullet)")
