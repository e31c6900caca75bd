"""The numba scorer of :mod:`zenav.policy.dwa`: every (v, w) of the dynamic window rolled
out (``predict_trajectory``) and scored against the scan's points."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def score(
    vs: np.ndarray,
    ws: np.ndarray,
    v0: float,
    w0: float,
    amax: float,
    alphamax: float,
    pts: np.ndarray,
    gx: float,
    gy: float,
    steps: int,
    dt: float,
    radius: float,
    margin: float,
    cap: float,
    vmax: float,
    wh: float,
    wg: float,
    wc: float,
    wv: float,
) -> tuple[float, float, bool]:
    best = np.inf
    bv, bw = 0.0, 0.0
    found = False
    gd0 = math.sqrt(gx * gx + gy * gy)
    for v in vs:
        for w in ws:
            # predict_trajectory: the twist ramps from (v0, w0) to the sample (v, w) within the
            # acceleration limits, as the robot will
            x, y, th = 0.0, 0.0, 0.0
            cv, cw = v0, w0
            clear = np.inf
            for _ in range(steps):
                cv += min(max(v - cv, -amax * dt), amax * dt)
                cw += min(max(w - cw, -alphamax * dt), alphamax * dt)
                x += cv * math.cos(th) * dt
                y += cv * math.sin(th) * dt
                th += cw * dt
                m2 = np.inf  # nearest point, squared (one sqrt per step)
                for k in range(pts.shape[0]):
                    dx, dy = pts[k, 0] - x, pts[k, 1] - y
                    d2 = dx * dx + dy * dy
                    if d2 < m2:
                        m2 = d2
                d = math.sqrt(m2) - radius
                if d < clear:
                    clear = d
                if clear < margin:
                    break
            if clear < margin:
                continue
            ex, ey = gx - x, gy - y
            head = abs((math.atan2(ey, ex) - th + math.pi) % (2 * math.pi) - math.pi) / math.pi
            # progress toward the goal, relative to the most the horizon allows
            goal = (math.sqrt(ex * ex + ey * ey) - gd0) / (vmax * steps * dt)
            near = max(0.0, 1.0 - clear / cap)
            cost = wh * head + wg * goal + wc * near - wv * v / vmax
            if cost < best:
                best, bv, bw, found = cost, v, w, True
    return bv, bw, found
