"""The learned low-level policy's observation, assembled identically in training and deployment.

One frame (paper, Sec. III-C) is: the scan min-pooled 1080 -> 36, the obstacles within d_s as
(d, theta) sorted by threat (farthest first, nearest last, ties by theta descending) and
front-padded to 36 entries with (d_s, 0), the odometry twist (v, w), and the sub-goal polar
(d, theta). The policy sees the current frame and the previous ``history - 1`` frames,
newest first.

Scaling (so every input is O(1)): ranges / range_max, obstacle distances / d_s, bearings / pi,
v / v_max, w / w_max, sub-goal distance / range_max (clipped to 1) and its bearing as
(cos, sin) so that a sub-goal straight behind does not jump between +1 and -1.

Optionally (``FeatureSpec.movers``, an addition to the paper: docs/learning.md) a frame also
carries one flag per pooled sector: whether a moving object is in it, by the free-space test
of the crowd switch (a run of returns within ``mover_distance`` where the scan ``mover_lag``
ticks before saw through; :class:`MoverHistory`), from the scan and odometry alone.

Everything is batched over a leading env axis: the training env calls it for N envs, the
deployed controller for one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from zenav.perception.core import PerceptionConfig


@dataclass(frozen=True)
class FeatureSpec:
    """What fixes the observation layout, its scaling and the action mapping; stored in every
    model's metadata and compared on load. Built from the perception config and the robot's
    limits. v_min, v_max [m/s], w_max [rad/s]: the command range of the policy's actions."""

    beams: int
    pool: int
    range_max: float
    safe_distance: float
    v_min: float
    v_max: float
    w_max: float
    history: int
    #: the mover flags per sector and their free-space test (lag [ticks], margin [m], run
    #: [beams], distance [m]); a model from before the flags reads as without them
    #: (zenav.policy.nets.read_actor)
    movers: bool = False
    mover_lag: int = 3
    mover_margin: float = 0.15
    mover_run: int = 4
    mover_distance: float = 3.0

    @classmethod
    def make(
        cls,
        pcfg: PerceptionConfig,
        v_min: float,
        v_max: float,
        w_max: float,
        history: int,
        movers: MoverTest | None = None,
    ) -> FeatureSpec:
        m = movers or MoverTest()
        return cls(
            pcfg.beams,
            pcfg.pool,
            float(pcfg.range_max),
            float(pcfg.safe_distance),
            float(v_min),
            float(v_max),
            float(w_max),
            int(history),
            movers is not None,
            m.lag,
            m.margin,
            m.run,
            m.distance,
        )

    @property
    def mover_test(self) -> MoverTest | None:
        if not self.movers:
            return None
        return MoverTest(self.mover_lag, self.mover_margin, self.mover_run, self.mover_distance)

    @property
    def sectors(self) -> int:
        return self.beams // self.pool

    @property
    def frame_dim(self) -> int:
        return self.sectors * (4 if self.movers else 3) + 2 + 3

    @property
    def obs_dim(self) -> int:
        return self.frame_dim * self.history


def pool_batch(scans: np.ndarray, pcfg: PerceptionConfig) -> tuple[np.ndarray, np.ndarray]:
    """Batched :func:`zenav.perception.core.min_pool`: scans float[N, beams] ->
    (float32[N, 36] pooled ranges [m], float64[N, 36] bearing of each minimum [rad])."""
    n = scans.shape[0]
    # NaN and inf read range_max, as in min_pool
    r = np.fmin(np.asarray(scans, np.float64), pcfg.range_max).reshape(n, -1, pcfg.pool)
    k = np.argmin(r, axis=2)
    vals = np.take_along_axis(r, k[..., None], axis=2)[..., 0]
    ang = pcfg.angles().reshape(-1, pcfg.pool)
    bearings = ang[np.arange(ang.shape[0])[None, :], k]
    return vals.astype(np.float32), bearings


def obstacles_batch(pooled: np.ndarray, bearings: np.ndarray, safe_distance: float) -> np.ndarray:
    """Batched ``padded_obstacles(obstacle_list(...))``: float32[N, 36, 2] (d, theta), sorted
    by threat, entries beyond d_s replaced by the (d_s, 0) padding (which sorts first)."""
    keep = pooled < safe_distance
    d = np.where(keep, pooled.astype(np.float64), safe_distance)
    th = np.where(keep, bearings, 0.0)
    order = np.lexsort((-th, -d), axis=-1)
    out = np.empty((*pooled.shape, 2), np.float32)
    out[..., 0] = np.take_along_axis(d, order, -1)
    out[..., 1] = np.take_along_axis(th, order, -1)
    return out


def frame_features(
    pooled: np.ndarray,
    obstacles: np.ndarray,
    v: np.ndarray,
    w: np.ndarray,
    sub_d: np.ndarray,
    sub_th: np.ndarray,
    spec: FeatureSpec,
    movers: np.ndarray | None = None,
) -> np.ndarray:
    """float32[N, frame_dim]: one scaled frame per env (see the module docstring); ``movers``
    bool[N, sectors], the mover flags, when ``spec.movers``."""
    n = pooled.shape[0]
    out = np.empty((n, spec.frame_dim), np.float32)
    k = spec.sectors
    out[:, :k] = pooled / spec.range_max
    out[:, k : 3 * k : 2] = obstacles[..., 0] / spec.safe_distance
    out[:, k + 1 : 3 * k : 2] = obstacles[..., 1] / math.pi
    out[:, 3 * k] = v / spec.v_max
    out[:, 3 * k + 1] = w / spec.w_max
    out[:, 3 * k + 2] = np.minimum(sub_d / spec.range_max, 1.0)
    out[:, 3 * k + 3] = np.cos(sub_th)
    out[:, 3 * k + 4] = np.sin(sub_th)
    if spec.movers:
        if movers is None:
            raise ValueError("features: the spec has mover flags and none were given")
        out[:, 3 * k + 5 :] = movers
    return out


@dataclass(frozen=True)
class MoverTest:
    """The free-space test for moving objects (``CrowdConfig`` in zenav/policy/lowlevel.py
    names the same parameters): a return within ``distance`` [m] moved in when its place, seen
    from the pose of the scan ``lag`` ticks before, lies ``margin`` [m] or more nearer than
    that scan's ray toward it and both neighbours reached, on ``run`` or more consecutive
    beams."""

    lag: int = 3
    margin: float = 0.15
    run: int = 4
    distance: float = 3.0

    def __post_init__(self) -> None:
        if self.lag < 1 or self.run < 1 or self.margin < 0:
            raise ValueError("mover test: need lag >= 1, run >= 1 and margin >= 0")

    def fields(self) -> dict[str, Any]:
        return {
            "mover_lag": self.lag,
            "mover_margin": self.margin,
            "mover_run": self.run,
            "mover_distance": self.distance,
        }


def moved_in(
    r: np.ndarray,
    pose: np.ndarray,
    old: np.ndarray,
    old_pose: np.ndarray,
    angles: np.ndarray,
    angle_min: float,
    increment: float,
    test: MoverTest,
) -> np.ndarray:
    """bool[N, beams]: the returns of scans ``r`` float[N, beams] (inf or NaN: none) at poses
    float[N, 3] that moved in since scans ``old`` (no return read as range_max) at
    ``old_pose``, in runs of at least ``test.run`` consecutive beams (see :class:`MoverTest`).
    A static return never does: the earlier ray toward it ended at it or before it. The
    numpy twin of the compiled :func:`zenav.policy.mover_kernels.moved_in_row`, flag for
    flag; only the returns within ``test.distance`` are transformed."""
    r = np.asarray(r, np.float64)
    hit = np.zeros(r.shape, bool)
    i, b = np.nonzero(r <= test.distance)  # false for inf and NaN
    if len(b):
        rb = r[i, b]
        a = angles[b] + pose[i, 2]
        dx = pose[i, 0] + rb * np.cos(a) - old_pose[i, 0]
        dy = pose[i, 1] + rb * np.sin(a) - old_pose[i, 1]
        reach = ray_reach(old)
        hit[i, b] = seen_through(
            dx, dy, reach, i, old_pose[i, 2], angle_min, increment, test.margin
        )
    return in_runs(hit, test.run)


def ray_reach(scans: np.ndarray) -> np.ndarray:
    """float[N, beams]: how far each beam's ray and both its neighbours (round the scan)
    reached, of scans float[N, beams] (no return read as range_max): the reach that
    :func:`seen_through` compares a place with."""
    s = np.asarray(scans, np.float64)
    pad = np.concatenate([s[:, -1:], s, s[:, :1]], axis=1)
    return np.minimum(np.minimum(pad[:, :-2], pad[:, 1:-1]), pad[:, 2:])


def seen_through(
    dx: np.ndarray,
    dy: np.ndarray,
    reach: np.ndarray,
    i: np.ndarray | int,
    old_th: np.ndarray | float,
    angle_min: float,
    increment: float,
    margin: float,
) -> np.ndarray:
    """bool[k]: whether the places (dx, dy) float[k] [m], relative to the positions of
    earlier scans (rows ``i`` of their :func:`ray_reach` ``reach`` float[N, beams]) at
    headings ``old_th`` [rad], lie ``margin`` [m] or more nearer than those scans' rays toward
    them and both neighbours reached (the core of :func:`moved_in`)."""
    # each place's beam as the old scan saw it
    j = np.rint((np.arctan2(dy, dx) - old_th - angle_min) / increment).astype(np.int64)
    return reach[i, j % reach.shape[1]] > np.hypot(dx, dy) + margin


def in_runs(hit: np.ndarray, run: int) -> np.ndarray:
    """bool[N, n]: the entries of ``hit`` bool[N, n] that lie in a run of at least ``run``
    consecutive true entries along the last axis (not wrapping round)."""
    hit = np.asarray(hit, bool)
    if run <= 1:
        return hit
    out = np.zeros_like(hit)
    windows = hit.shape[-1] - run + 1
    if windows <= 0:
        return out
    full = hit[:, :windows].copy()  # full[i]: hit[i : i + run] all true
    for k in range(1, run):
        full &= hit[:, k : k + windows]
    for k in range(run):  # a beam is in a run when one of the windows covering it is full
        out[:, k : k + windows] |= full
    return out


class MoverHistory:
    """This tick's and the last ``test.lag`` ticks' scans and poses of N envs, for the
    free-space test: ``update`` stores this tick's scan and returns the sector flags (none set
    until there are ``lag`` earlier scans). ``compiled``: in one numba pass
    (:func:`zenav.policy.mover_kernels.mover_update`: the trainers' many envs); else in numpy
    (:func:`moved_in`: the deployed controller's one scan a tick, which so need not load numba,
    LLVM and scipy, some 130 MB). The two flag the same sectors."""

    def __init__(
        self, n: int, pcfg: PerceptionConfig, test: MoverTest, compiled: bool = True
    ) -> None:
        self._update: Any = None
        if compiled:
            # imported with the first compiled history: a process that keeps none need not
            # load numba
            from zenav.policy.mover_kernels import mover_update

            self._update = mover_update
        self.test = test
        self.angles = pcfg.angles().astype(np.float64)
        self.angle_min, self.increment = float(pcfg.angle_min), float(pcfg.increment)
        self.range_max, self.pool = float(pcfg.range_max), pcfg.pool
        self.scans = np.zeros((n, test.lag + 1, pcfg.beams))
        self.poses = np.zeros((n, test.lag + 1, 3))
        self.count = np.zeros(n, np.int64)
        self.head = np.zeros(n, np.int64)

    def restart(self, idx: np.ndarray) -> None:
        """Forget envs ``idx``'s scans (a new world or goal)."""
        self.count[idx] = 0

    def update(self, idx: np.ndarray, scans: np.ndarray, poses: np.ndarray) -> np.ndarray:
        """Store envs ``idx``'s scans float[k, beams] at poses float[k, 3]; bool[k, sectors]."""
        idx = np.ascontiguousarray(idx, np.int64)
        r = np.ascontiguousarray(scans, np.float64)
        p = np.ascontiguousarray(poses, np.float64)
        sectors = r.shape[1] // self.pool
        out = np.zeros((len(idx), sectors), bool)
        if self._update is None:
            self._update_numpy(idx, r, p, out)
            return out
        t = self.test
        self._update(
            idx,
            r,
            p,
            self.scans,
            self.poses,
            self.head,
            self.count,
            self.angles,
            self.angle_min,
            self.increment,
            self.range_max,
            float(t.distance),
            float(t.margin),
            int(t.run),
            self.pool,
            out,
        )
        return out

    def _update_numpy(self, idx: np.ndarray, r: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
        """:meth:`update` in numpy: each env's ring, then the test against its oldest scan."""
        slots = self.scans.shape[1]
        self.head[idx] = (self.head[idx] + 1) % slots
        self.scans[idx, self.head[idx]] = np.where(np.isfinite(r), r, self.range_max)
        self.poses[idx, self.head[idx]] = p
        self.count[idx] += 1
        ready = np.flatnonzero(self.count[idx] >= slots)
        if not len(ready):
            return
        e = idx[ready]
        oldest = (self.head[e] + 1) % slots
        beams = moved_in(
            r[ready],
            p[ready],
            self.scans[e, oldest],
            self.poses[e, oldest],
            self.angles,
            self.angle_min,
            self.increment,
            self.test,
        )
        k = out.shape[1] * self.pool
        out[ready] = beams[:, :k].reshape(len(ready), out.shape[1], self.pool).any(axis=2)


class FeatureHistory:
    """The last ``spec.history`` frames of N envs, newest first, as one flat observation."""

    def __init__(self, n: int, spec: FeatureSpec) -> None:
        self.spec = spec
        self.buf = np.zeros((n, spec.history, spec.frame_dim), np.float32)

    def fill(self, idx: np.ndarray, frames: np.ndarray) -> None:
        """Start envs ``idx`` afresh: every slot holds their current frame (float32[k, F])."""
        self.buf[idx] = frames[:, None, :]

    def push(self, frames: np.ndarray) -> None:
        """Append one frame per env (float32[N, F]); the oldest drops out."""
        self.buf[:, 1:] = self.buf[:, :-1]
        self.buf[:, 0] = frames

    def obs(self) -> np.ndarray:
        """float32[N, history * F] (a copy)."""
        return self.buf.reshape(self.buf.shape[0], -1).copy()


def to_command(a: np.ndarray, v_min: float, v_max: float, w_max: float) -> np.ndarray:
    """Normalized actions float[N, 2] in [-1, 1] (clipped) -> commands float64[N, 2] (v, w)."""
    a = np.clip(np.asarray(a, np.float64), -1.0, 1.0)
    out = np.empty_like(a)
    out[:, 0] = v_min + (a[:, 0] + 1.0) * 0.5 * (v_max - v_min)
    out[:, 1] = a[:, 1] * w_max
    return out
