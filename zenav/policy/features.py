"""The learned low-level policy's observation, assembled identically in training and deployment.

One frame (paper, Sec. III-C) is: the scan min-pooled 1080 -> 36, the obstacles within d_s as
(d, theta) sorted by threat (farthest first, nearest last, ties by theta descending) and
front-padded to 36 entries with (d_s, 0), the odometry twist (v, w), and the sub-goal polar
(d, theta). The policy sees the current frame and the previous ``history - 1`` frames,
newest first.

Scaling (so every input is O(1)): ranges / range_max, obstacle distances / d_s, bearings / pi,
v / v_max, w / w_max, sub-goal distance / range_max (clipped to 1) and its bearing as
(cos, sin) so that a sub-goal straight behind does not jump between +1 and -1.

Everything is batched over a leading env axis: the training env calls it for N envs, the
deployed controller for one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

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

    @classmethod
    def make(
        cls, pcfg: PerceptionConfig, v_min: float, v_max: float, w_max: float, history: int
    ) -> FeatureSpec:
        return cls(
            pcfg.beams,
            pcfg.pool,
            float(pcfg.range_max),
            float(pcfg.safe_distance),
            float(v_min),
            float(v_max),
            float(w_max),
            int(history),
        )

    @property
    def sectors(self) -> int:
        return self.beams // self.pool

    @property
    def frame_dim(self) -> int:
        return self.sectors * 3 + 2 + 3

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
) -> np.ndarray:
    """float32[N, frame_dim]: one scaled frame per env (see the module docstring)."""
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
    return out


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
