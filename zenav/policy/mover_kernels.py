"""Compiled (numba) kernels of the crowd switch's free-space test and of
:class:`zenav.policy.features.MoverHistory`, which the deployed controller runs every tick: a
module of their own, so that importing the features does not load numba."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def moved_in_row(
    r: np.ndarray,
    pose: np.ndarray,
    old: np.ndarray,
    old_pose: np.ndarray,
    angles: np.ndarray,
    angle_min: float,
    increment: float,
    distance: float,
    margin: float,
    run: int,
    out: np.ndarray,
) -> None:
    """``out`` bool[beams]: the returns of scan ``r`` float[beams] (inf or NaN: none) at
    ``pose`` (x, y, yaw) that moved in since scan ``old`` (no return read as range_max) at
    ``old_pose``, in runs of at least ``run`` consecutive beams (see
    :class:`zenav.policy.features.MoverTest`): a return within ``distance`` whose place, seen
    from ``old_pose``, lies ``margin`` or more nearer than the old ray toward it and both its
    neighbours reached. A static return never does: the earlier ray toward it ended at it or
    before it."""
    n = r.shape[0]
    length = 0  # of the run of hits ending before beam b
    for b in range(n + 1):
        hit = False
        if b < n and r[b] <= distance:  # false for inf and NaN
            a = angles[b] + pose[2]
            dx = pose[0] + r[b] * np.cos(a) - old_pose[0]
            dy = pose[1] + r[b] * np.sin(a) - old_pose[1]
            j = int(np.rint((np.arctan2(dy, dx) - old_pose[2] - angle_min) / increment)) % n
            seen = min(old[j], old[(j + 1) % n], old[(j - 1) % n])
            hit = seen > np.hypot(dx, dy) + margin
        if hit:
            length += 1
            continue
        for k in range(b - length, b):
            out[k] = length >= run
        if b < n:
            out[b] = False
        length = 0


@njit(cache=True)
def mover_update(
    idx: np.ndarray,
    r: np.ndarray,
    pose: np.ndarray,
    scans: np.ndarray,
    poses: np.ndarray,
    head: np.ndarray,
    count: np.ndarray,
    angles: np.ndarray,
    angle_min: float,
    increment: float,
    range_max: float,
    distance: float,
    margin: float,
    run: int,
    pool: int,
    out: np.ndarray,
) -> None:
    """:meth:`zenav.policy.features.MoverHistory.update` in one compiled pass: store each
    env's scan (no return read as range_max) and pose in its ring, then flag the sectors of the
    returns that moved in since the ring's oldest scan."""
    slots = scans.shape[1]
    beams = np.zeros(r.shape[1], np.bool_)
    for i in range(idx.shape[0]):
        e = idx[i]
        head[e] = (head[e] + 1) % slots
        for b in range(r.shape[1]):
            x = r[i, b]
            scans[e, head[e], b] = x if np.isfinite(x) else range_max
        poses[e, head[e]] = pose[i]
        count[e] += 1
        out[i] = False
        if count[e] < slots:
            continue
        oldest = (head[e] + 1) % slots
        moved_in_row(
            r[i], pose[i], scans[e, oldest], poses[e, oldest], angles, angle_min, increment,
            distance, margin, run, beams,
        )  # fmt: skip
        for b in range(r.shape[1]):
            if beams[b]:
                out[i, b // pool] = True
