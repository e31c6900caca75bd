"""The PyBullet backend: the same World, seen through PyBullet's collision engine.

Walls and furniture are one static multi-shape body of boxes and cylinders (walls as boxes of
the wall thickness, 1 m tall); pedestrians are kinematic cylinders moved each step; the robot is
a cylinder of its footprint radius, in its own collision group so the lidar's rays
(``rayTestBatch``, at most 16384 per call) do not see it. Clearance comes from
``getClosestPoints``. Uses ``p.DIRECT`` and loads with rendering off.
"""

from __future__ import annotations

import math

import numpy as np
import pybullet as p

from zenav.sim.robot import RobotProfile
from zenav.sim.world import SimConfig, World
from zenav.worlds.scenario import Scenario, wall_rects

#: Height of every body [m] and of the lidar plane [m].
BODY_HEIGHT = 1.0
LIDAR_HEIGHT = 0.3
#: Collision groups: scene bodies, the robot.
GROUP_SCENE = 1
GROUP_ROBOT = 2
#: Only surfaces within this distance are reported by getClosestPoints [m].
CLEARANCE_QUERY = 1.0
MAX_RAYS_PER_CALL = 16384


class PyBulletWorld(World):
    """PyBullet backend of :class:`~zenav.sim.world.World`."""

    backend = "pybullet"

    def __init__(
        self, scenario: Scenario, config: SimConfig | None = None, robot: RobotProfile | None = None
    ) -> None:
        self._cid = p.connect(p.DIRECT)
        self._statics: list[int] = []
        self._static_set: set[int] = set()
        self._peds: list[int] = []
        self._ped_shape = -1
        super().__init__(scenario, config, robot)
        shape = p.createCollisionShape(
            p.GEOM_CYLINDER, radius=self.robot.radius, height=BODY_HEIGHT, physicsClientId=self._cid
        )
        self._robot_body = p.createMultiBody(
            0, shape, basePosition=[0, 0, BODY_HEIGHT / 2], physicsClientId=self._cid
        )
        p.setCollisionFilterGroupMask(
            self._robot_body, -1, GROUP_ROBOT, GROUP_SCENE, physicsClientId=self._cid
        )
        n = self.robot.lidar_beams
        if n > MAX_RAYS_PER_CALL:
            raise ValueError(f"rayTestBatch takes at most {MAX_RAYS_PER_CALL} rays")

    def _load_geometry(self) -> None:
        c = self._cid
        p.configureDebugVisualizer(p.COV_ENABLE_RENDERING, 0, physicsClientId=c)
        for b in self._statics:
            p.removeBody(b, physicsClientId=c)
        self._statics = []
        sc = self.scenario
        rects = [
            *wall_rects(sc),
            *((b.center[0], b.center[1], b.size[0], b.size[1], b.yaw) for b in sc.boxes),
        ]
        # One static body per shape: PyBullet's compound shapes (createCollisionShapeArray)
        # were seen to drop some of their children from ray tests.
        for cx, cy, lx, ly, yaw in rects:
            shape = p.createCollisionShape(
                p.GEOM_BOX, halfExtents=[lx / 2, ly / 2, BODY_HEIGHT / 2], physicsClientId=c
            )
            self._statics.append(
                p.createMultiBody(
                    0,
                    shape,
                    basePosition=[cx, cy, BODY_HEIGHT / 2],
                    baseOrientation=p.getQuaternionFromEuler([0, 0, yaw]),
                    physicsClientId=c,
                )
            )
        for cyl in sc.cylinders:
            shape = p.createCollisionShape(
                p.GEOM_CYLINDER, radius=cyl.radius, height=BODY_HEIGHT, physicsClientId=c
            )
            self._statics.append(
                p.createMultiBody(
                    0,
                    shape,
                    basePosition=[cyl.center[0], cyl.center[1], BODY_HEIGHT / 2],
                    physicsClientId=c,
                )
            )
        for b in self._statics:
            p.setCollisionFilterGroupMask(
                b, -1, GROUP_SCENE, GROUP_SCENE | GROUP_ROBOT, physicsClientId=c
            )
        self._static_set = set(self._statics)
        p.configureDebugVisualizer(p.COV_ENABLE_RENDERING, 1, physicsClientId=c)

    def _sync_pedestrians(self) -> None:
        c = self._cid
        ps = self.peds
        if ps.count and (self._ped_shape < 0 or getattr(self, "_ped_radius", None) != ps.radius):
            for b in self._peds:
                p.removeBody(b, physicsClientId=c)
            self._peds = []
            self._ped_shape = p.createCollisionShape(
                p.GEOM_CYLINDER, radius=ps.radius, height=BODY_HEIGHT, physicsClientId=c
            )
            self._ped_radius = ps.radius
        while len(self._peds) < ps.count:
            b = p.createMultiBody(0, self._ped_shape, basePosition=[0, 0, -10], physicsClientId=c)
            p.setCollisionFilterGroupMask(
                b, -1, GROUP_SCENE, GROUP_SCENE | GROUP_ROBOT, physicsClientId=c
            )
            self._peds.append(b)
        for i, b in enumerate(self._peds):
            if i < ps.count:
                xy = [ps.pos[i, 0], ps.pos[i, 1], BODY_HEIGHT / 2]
            else:
                xy = [0.0, 0.0, -10.0 - 2 * i]  # parked below the floor, out of every ray
            p.resetBasePositionAndOrientation(b, xy, [0, 0, 0, 1], physicsClientId=c)
        # Moving a static body does not refresh its broad-phase bounds: ray tests would still
        # see the pedestrians where they were. performCollisionDetection updates them.
        p.performCollisionDetection(physicsClientId=c)

    def _cast(self, pose: np.ndarray) -> np.ndarray:
        rb = self.robot
        ang = pose[2] + rb.beam_angles()
        o = np.array([pose[0], pose[1], LIDAR_HEIGHT])
        frm = np.tile(o, (rb.lidar_beams, 1))
        to = frm.copy()
        to[:, 0] += rb.lidar_range_max * np.cos(ang)
        to[:, 1] += rb.lidar_range_max * np.sin(ang)
        hits = p.rayTestBatch(
            frm.tolist(), to.tolist(), collisionFilterMask=GROUP_SCENE, physicsClientId=self._cid
        )
        out = np.full(rb.lidar_beams, np.inf, dtype=np.float32)
        for i, h in enumerate(hits):
            if h[0] >= 0:
                out[i] = max(h[2] * rb.lidar_range_max, rb.lidar_range_min)
        return out

    def _clearance(self, x: float, y: float) -> tuple[float, float]:
        c = self._cid
        p.resetBasePositionAndOrientation(
            self._robot_body, [x, y, BODY_HEIGHT / 2], [0, 0, 0, 1], physicsClientId=c
        )
        r = self.robot.radius
        q = CLEARANCE_QUERY + r
        near = (
            p.getOverlappingObjects(
                [x - q, y - q, 0.0], [x + q, y + q, BODY_HEIGHT], physicsClientId=c
            )
            or []
        )
        ds = dp = math.inf
        peds = set(self._peds[: self.peds.count])
        for body, _link in near:
            if body == self._robot_body or (body not in self._static_set and body not in peds):
                continue
            pts = p.getClosestPoints(self._robot_body, body, CLEARANCE_QUERY, physicsClientId=c)
            d = min((pt[8] for pt in pts), default=math.inf) + r
            if body in peds:
                dp = min(dp, d)
            else:
                ds = min(ds, d)
        return ds, dp

    def close(self) -> None:
        if self._cid >= 0 and p.isConnected(self._cid):
            p.disconnect(self._cid)
        self._cid = -1
