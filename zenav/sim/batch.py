"""Batched fast backend: N independent worlds stepped together by env-parallel numba kernels.

Same kinematics, pedestrians, collision response and ray caster as
:class:`~zenav.sim.world.FastWorld` (the same kernels), with geometry and pedestrians held in
padded arrays. Each env can hold its own scenario (procedural training maps).

Shapes: N envs, S segments, C circles, P pedestrians, W waypoints, n beams.
"""

from __future__ import annotations

import numpy as np

from zenav.sim import kernels
from zenav.sim.motion import wrap
from zenav.sim.robot import RobotProfile, load_robot
from zenav.sim.world import SimConfig, init_pedestrians
from zenav.worlds.scenario import Scenario, sample_task

#: Where pedestrians believe an invisible robot is [m]: beyond every interaction cutoff.
_INVISIBLE = 1e9


class BatchWorld:
    """N worlds. ``set_scenario(e, sc)``, ``reset(e, seed)``, then ``step(cmds)`` / ``scans()``.

    Attributes (views, do not modify): pose float64[N, 3] (x, y, yaw); twist float64[N, 2]
    (v, w); collisions int64[N] events; in_collision bool[N]; start float64[N, 3];
    goal float64[N, 2]; time float64[N] [s].
    """

    def __init__(
        self, n: int, config: SimConfig | None = None, robot: RobotProfile | None = None
    ) -> None:
        self.n = n
        self.config = config or SimConfig()
        self.robot = robot or load_robot(self.config.robot)
        self.scenarios: list[Scenario | None] = [None] * n
        self._params = self.config.pedestrians.as_array()
        rb = self.robot
        self._limits = np.array([rb.v_min, rb.v_max, rb.w_max, rb.a_max, rb.alpha_max, rb.radius])
        self.segs = np.zeros((n, 1, 4))
        self.nseg = np.zeros(n, dtype=np.int64)
        self.circles = np.zeros((n, 1, 3))
        self.ncirc = np.zeros(n, dtype=np.int64)
        P = self.config.max_pedestrians
        self.ped_pos = np.zeros((n, P, 2))
        self.ped_vel = np.zeros((n, P, 2))
        self.ped_v0 = np.zeros((n, P))
        self.routes = np.zeros((n, P, 1, 2))
        self.route_len = np.ones((n, P), dtype=np.int64)
        self.route_idx = np.zeros((n, P), dtype=np.int64)
        self.npeds = np.zeros(n, dtype=np.int64)
        self.ped_r = np.full(n, 0.25)
        self.pose = np.zeros((n, 3))
        self.twist = np.zeros((n, 2))
        self.collisions = np.zeros(n, dtype=np.int64)
        self.in_collision = np.zeros(n, dtype=bool)
        self.start = np.zeros((n, 3))
        self.goal = np.zeros((n, 2))
        self.time = np.zeros(n)
        self._blocked = np.zeros(n, dtype=bool)
        self._robot_state = np.zeros((n, 5))
        #: per env: do its pedestrians see (and so avoid) the robot? False: the robot is
        #: invisible to their social force (CrowdNav's setting), they walk as if it were not there
        self.ped_sees_robot = np.ones(n, dtype=bool)
        self._scan = np.zeros((n, rb.lidar_beams), dtype=np.float32)

    @staticmethod
    def _grow(a: np.ndarray, axis: int, size: int) -> np.ndarray:
        if a.shape[axis] >= size:
            return a
        shape = list(a.shape)
        shape[axis] = size
        b = np.zeros(shape, dtype=a.dtype)
        b[tuple(slice(0, s) for s in a.shape)] = a
        return b

    def set_scenario(self, e: int, sc: Scenario) -> None:
        """Give env ``e`` the scenario ``sc`` (call :meth:`reset` for it next)."""
        g = sc.geometry()
        self.segs = self._grow(self.segs, 1, len(g.segments))
        self.circles = self._grow(self.circles, 1, len(g.circles))
        self.segs[e, : len(g.segments)] = g.segments
        self.nseg[e] = len(g.segments)
        self.circles[e, : len(g.circles)] = g.circles
        self.ncirc[e] = len(g.circles)
        self.scenarios[e] = sc

    def reset(
        self,
        e: int,
        seed: int,
        task: int | None = None,
        peds: int | None = None,
        ped_speed: float | None = None,
        start: np.ndarray | None = None,
        goal: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Start a new episode in env ``e`` (same draws as ``World.reset`` with this seed)."""
        sc = self.scenarios[e]
        if sc is None:
            raise ValueError(f"env {e} has no scenario")
        rng = np.random.default_rng(seed)
        if start is None or goal is None:
            start, goal = sample_task(sc, rng, self.robot.radius, self.config.spawn_margin, task)
        count = sc.pedestrians.count if peds is None else peds
        if count > self.config.max_pedestrians:
            raise ValueError(
                f"{count} pedestrians exceed max_pedestrians={self.config.max_pedestrians}"
            )
        speed = sc.pedestrians.speed if ped_speed is None else ped_speed
        ps = init_pedestrians(
            sc,
            sc.geometry(),
            rng,
            np.asarray(start),
            np.asarray(goal),
            count,
            speed,
            self.config.pedestrians,
        )
        self.routes = self._grow(self.routes, 2, ps.routes.shape[1])
        self.ped_pos[e] = 0
        self.ped_vel[e] = 0
        self.ped_pos[e, :count] = ps.pos
        self.ped_v0[e, :count] = ps.v0
        self.routes[e, :count] = 0
        self.routes[e, :count, : ps.routes.shape[1]] = ps.routes
        self.route_len[e, :count] = ps.route_len
        self.route_idx[e, :count] = 0
        self.npeds[e] = count
        self.ped_r[e] = ps.radius
        self.start[e] = start
        self.goal[e] = goal
        self.pose[e] = start
        self.pose[e, 2] = wrap(float(start[2]))
        self.twist[e] = 0
        self.collisions[e] = 0
        self.in_collision[e] = False
        self.time[e] = 0
        return np.array(start, dtype=np.float64), np.array(goal, dtype=np.float64)

    def step(self, cmds: np.ndarray) -> None:
        """Advance every env one control period with cmds float[N, 2] (v, w)."""
        dt = self.config.dt
        cmds = np.ascontiguousarray(cmds, dtype=np.float64)
        kernels.robot_step_batch(
            self.pose,
            self.twist,
            cmds,
            self._limits,
            dt,
            self.segs,
            self.nseg,
            self.circles,
            self.ncirc,
            self.ped_pos,
            self.npeds,
            self.ped_r,
            self._blocked,
        )
        rs = self._robot_state
        rs[:, 0] = self.pose[:, 0]
        rs[:, 1] = self.pose[:, 1]
        rs[:, 2] = self.twist[:, 0] * np.cos(self.pose[:, 2])
        rs[:, 3] = self.twist[:, 0] * np.sin(self.pose[:, 2])
        rs[:, 4] = self.robot.radius
        rs[~self.ped_sees_robot, :2] = _INVISIBLE
        kernels.social_force_batch(
            self.ped_pos,
            self.ped_vel,
            self.ped_v0,
            self.npeds,
            self.routes,
            self.route_len,
            self.route_idx,
            self.ped_r,
            self.segs,
            self.nseg,
            self.circles,
            self.ncirc,
            rs,
            dt,
            self._params,
        )
        d = np.hypot(
            self.ped_pos[..., 0] - self.pose[:, None, 0],
            self.ped_pos[..., 1] - self.pose[:, None, 1],
        )
        valid = np.arange(self.ped_pos.shape[1])[None, :] < self.npeds[:, None]
        overlap = (valid & (d < self.robot.radius + self.ped_r[:, None])).any(1)
        now = self._blocked | overlap
        self.collisions += now & ~self.in_collision
        self.in_collision[:] = now
        self.time += dt

    def scans(self) -> np.ndarray:
        """float32[N, n] noiseless ranges of every env (a view reused by the next call)."""
        rb = self.robot
        kernels.cast_batch(
            self.pose,
            rb.lidar_angle_min,
            rb.lidar_increment,
            rb.lidar_range_min,
            rb.lidar_range_max,
            self.segs,
            self.nseg,
            self.circles,
            self.ncirc,
            self.ped_pos,
            self.npeds,
            self.ped_r,
            self._scan,
        )
        return self._scan

    def pedestrians(self, e: int) -> np.ndarray:
        """float64[P, 4] (x, y, vx, vy) of env ``e``."""
        k = self.npeds[e]
        return np.concatenate([self.ped_pos[e, :k], self.ped_vel[e, :k]], axis=1)
