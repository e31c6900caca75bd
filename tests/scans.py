"""Hand-built scans for the tests: exact ranges to circles and a wall, in the odom frame."""

from __future__ import annotations

import numpy as np


def circle_ranges(
    angles: np.ndarray,
    circles: list[tuple[float, float, float]],
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
    wall_x: float | None = None,
    range_max: float = 6.0,
) -> np.ndarray:
    """Ranges along robot-frame bearings ``angles`` from ``pose`` to circles (x, y, r) and an
    infinite wall x = wall_x; inf beyond ``range_max``."""
    r = np.full(np.shape(angles), np.inf)
    a = np.asarray(angles, np.float64) + pose[2]
    c, s = np.cos(a), np.sin(a)
    for cx, cy, rad in circles:
        dx, dy = cx - pose[0], cy - pose[1]
        proj = dx * c + dy * s
        perp2 = dx * dx + dy * dy - proj * proj
        hit = (perp2 <= rad * rad) & (proj > 0)
        r = np.where(hit, np.minimum(r, proj - np.sqrt(np.maximum(rad * rad - perp2, 0))), r)
    if wall_x is not None:
        with np.errstate(divide="ignore"):
            t = (wall_x - pose[0]) / c
        r = np.where((t > 0) & np.isfinite(t), np.minimum(r, t), r)
    return np.where(r <= range_max, r, np.inf)
