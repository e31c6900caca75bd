"""numba kernels of the fast backend: 2D ray casting, footprint clearance, social forces.

All geometry is in the world frame [m, rad]. Segments are float64[S, 4] (x1, y1, x2, y2);
circles float64[C, 3] (x, y, r). Batched kernels take a leading env axis and padded arrays with
per-env counts; they run env-parallel (``prange``) on the available cores.

The ray caster culls by angle: each segment or circle is tested only against the beams inside
its angular span seen from the lidar, so the cost is ~ (beams actually crossed) rather than
beams x shapes.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

TWO_PI = 2.0 * math.pi
#: Bisection steps that place a blocked robot at its point of contact (2^-10 of a step).
CONTACT_BISECTIONS = 10


@njit(cache=True)
def wrap_angle(a: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (a + math.pi) % TWO_PI - math.pi


@njit(cache=True)
def limit_twist(
    v: float,
    w: float,
    v_cmd: float,
    w_cmd: float,
    v_min: float,
    v_max: float,
    w_max: float,
    a_max: float,
    alpha_max: float,
    dt: float,
) -> tuple[float, float]:
    """Velocity and acceleration limits: the twist (v [m/s], w [rad/s]) reached after ``dt``."""
    v_cmd = min(max(v_cmd, v_min), v_max)
    w_cmd = min(max(w_cmd, -w_max), w_max)
    dv, dw = a_max * dt, alpha_max * dt
    return v + min(max(v_cmd - v, -dv), dv), w + min(max(w_cmd - w, -dw), dw)


@njit(cache=True)
def integrate(
    x: float, y: float, yaw: float, v: float, w: float, dt: float
) -> tuple[float, float, float]:
    """Exact unicycle motion over ``dt`` at constant (v, w): the new pose (yaw wrapped)."""
    if abs(w) < 1e-9:
        return x + v * dt * math.cos(yaw), y + v * dt * math.sin(yaw), yaw
    yaw2 = yaw + w * dt
    r = v / w
    return (
        x + r * (math.sin(yaw2) - math.sin(yaw)),
        y - r * (math.cos(yaw2) - math.cos(yaw)),
        wrap_angle(yaw2),
    )


@njit(cache=True, fastmath=False)
def _seg_dist(px: float, py: float, x1: float, y1: float, x2: float, y2: float) -> float:
    ex, ey = x2 - x1, y2 - y1
    ll = ex * ex + ey * ey
    t = 0.0
    if ll > 1e-18:
        t = ((px - x1) * ex + (py - y1) * ey) / ll
        t = min(1.0, max(0.0, t))
    dx, dy = x1 + t * ex - px, y1 + t * ey - py
    return math.sqrt(dx * dx + dy * dy)


@njit(cache=True)
def _beam_range(lo: float, span: float, inc: float, n: int) -> tuple[int, int]:
    i0 = math.ceil(lo / inc - 1e-9)
    i1 = math.floor((lo + span) / inc + 1e-9)
    if i1 - i0 + 1 > n:
        i1 = i0 + n - 1
    return i0, i1


@njit(cache=True)
def cast_scan(
    ox: float,
    oy: float,
    yaw: float,
    angle_min: float,
    inc: float,
    rmin: float,
    rmax: float,
    segs: np.ndarray,
    nseg: int,
    circles: np.ndarray,
    ncirc: int,
    dyn: np.ndarray,
    ndyn: int,
    dyn_r: float,
    out: np.ndarray,
) -> None:
    """One scan from (ox, oy, yaw) into ``out`` float32[n]: range [m] or inf beyond ``rmax``.

    Hits closer than ``rmin`` read ``rmin``. ``dyn`` float[D, >=2] are moving circles (pedestrians)
    of radius ``dyn_r``.
    """
    n = out.shape[0]
    best = np.full(n, np.inf)
    base = yaw + angle_min
    for k in range(nseg):
        x1 = segs[k, 0] - ox
        y1 = segs[k, 1] - oy
        x2 = segs[k, 2] - ox
        y2 = segs[k, 3] - oy
        # Segments are rectangle edges in counter-clockwise order: an edge whose outward normal
        # (ey, -ex) points away from the lidar is hidden behind its rectangle's front edges.
        if x1 * (y2 - y1) - y1 * (x2 - x1) >= 0.0:
            continue
        if _seg_dist(0.0, 0.0, x1, y1, x2, y2) > rmax:
            continue
        a1 = (math.atan2(y1, x1) - base) % TWO_PI
        a2 = (math.atan2(y2, x2) - base) % TWO_PI
        d = a2 - a1
        if d > math.pi:
            d -= TWO_PI
        elif d < -math.pi:
            d += TWO_PI
        lo = a1 if d >= 0 else a2
        span = abs(d)
        i0, i1 = _beam_range(lo, span, inc, n)
        ex, ey = x2 - x1, y2 - y1
        for ii in range(i0, i1 + 1):
            i = ii % n
            th = base + i * inc
            c, s = math.cos(th), math.sin(th)
            den = c * ey - s * ex
            if abs(den) < 1e-12:
                continue
            t = (x1 * ey - y1 * ex) / den
            u = (x1 * s - y1 * c) / den
            if t >= 0.0 and -1e-9 <= u <= 1.0 + 1e-9 and t < best[i]:
                best[i] = t
    for k in range(ncirc + ndyn):
        if k < ncirc:
            cx, cy, r = circles[k, 0] - ox, circles[k, 1] - oy, circles[k, 2]
        else:
            cx, cy, r = dyn[k - ncirc, 0] - ox, dyn[k - ncirc, 1] - oy, dyn_r
        dc = math.sqrt(cx * cx + cy * cy)
        if dc - r > rmax:
            continue
        if dc <= r:
            for i in range(n):
                best[i] = 0.0
            continue
        half = math.asin(r / dc)
        ac = (math.atan2(cy, cx) - base) % TWO_PI
        i0, i1 = _beam_range(ac - half, 2 * half, inc, n)
        for ii in range(i0, i1 + 1):
            i = ii % n
            th = base + i * inc
            c, s = math.cos(th), math.sin(th)
            proj = cx * c + cy * s
            perp2 = dc * dc - proj * proj
            if perp2 > r * r or proj <= 0:
                continue
            t = proj - math.sqrt(r * r - perp2)
            if t < best[i]:
                best[i] = t
    for i in range(n):
        b = best[i]
        if b > rmax:
            out[i] = np.inf
        elif b < rmin:
            out[i] = rmin
        else:
            out[i] = b


@njit(cache=True, parallel=True)
def cast_batch(
    poses: np.ndarray,
    angle_min: float,
    inc: float,
    rmin: float,
    rmax: float,
    segs: np.ndarray,
    nseg: np.ndarray,
    circles: np.ndarray,
    ncirc: np.ndarray,
    dyn: np.ndarray,
    ndyn: np.ndarray,
    dyn_r: np.ndarray,
    out: np.ndarray,
) -> None:
    """:func:`cast_scan` for N envs: poses float[N, 3], padded shapes, out float32[N, n]."""
    for e in prange(poses.shape[0]):
        cast_scan(
            poses[e, 0],
            poses[e, 1],
            poses[e, 2],
            angle_min,
            inc,
            rmin,
            rmax,
            segs[e],
            nseg[e],
            circles[e],
            ncirc[e],
            dyn[e],
            ndyn[e],
            dyn_r[e],
            out[e],
        )


@njit(cache=True)
def clearance(
    px: float,
    py: float,
    segs: np.ndarray,
    nseg: int,
    circles: np.ndarray,
    ncirc: int,
    dyn: np.ndarray,
    ndyn: int,
    dyn_r: float,
) -> tuple[float, float]:
    """(distance to the nearest static surface, to the nearest moving circle's surface) [m]."""
    ds = np.inf
    for k in range(nseg):
        d = _seg_dist(px, py, segs[k, 0], segs[k, 1], segs[k, 2], segs[k, 3])
        if d < ds:
            ds = d
    for k in range(ncirc):
        d = math.hypot(px - circles[k, 0], py - circles[k, 1]) - circles[k, 2]
        if d < ds:
            ds = d
    dd = np.inf
    for k in range(ndyn):
        d = math.hypot(px - dyn[k, 0], py - dyn[k, 1]) - dyn_r
        if d < dd:
            dd = d
    return ds, dd


@njit(cache=True)
def social_force_step(
    pos: np.ndarray,
    vel: np.ndarray,
    v0: np.ndarray,
    routes: np.ndarray,
    route_len: np.ndarray,
    route_idx: np.ndarray,
    radius: float,
    segs: np.ndarray,
    nseg: int,
    circles: np.ndarray,
    ncirc: int,
    robot: np.ndarray,
    dt: float,
    params: np.ndarray,
) -> None:
    """Advance P pedestrians by ``dt`` [s] with the social force model (Helbing & Molnar 1995).

    State arrays are updated in place (they belong to the world that calls this):
    pos, vel float[P, 2]; routes float[P, W, 2] waypoint loops; route_len int[P];
    route_idx int[P] current waypoint. robot: (x, y, vx, vy, radius), repels like a pedestrian.
    params (see PedestrianParams): tau, V0, sigma, delta_t, U0, R, phi, c_fov, v_max_factor,
    goal_tol, robot_V0_scale, substeps, ped_cutoff, wall_cutoff, robot_wall_scale.
    """
    tau, V0, sigma, delta_t, U0, R = (
        params[0],
        params[1],
        params[2],
        params[3],
        params[4],
        params[5],
    )
    cosphi, cfov, vmf, goal_tol, rscale = (
        math.cos(params[6]),
        params[7],
        params[8],
        params[9],
        params[10],
    )
    sub = max(1, int(params[11]))
    ped_cut, wall_cut, robot_wall = params[12], params[13], params[14]
    h = dt / sub
    P = pos.shape[0]
    f = np.zeros((P, 2))
    near = np.empty(P)
    for _ in range(sub):
        for a in range(P):
            gx = routes[a, route_idx[a], 0] - pos[a, 0]
            gy = routes[a, route_idx[a], 1] - pos[a, 1]
            gd = math.sqrt(gx * gx + gy * gy)
            if gd < goal_tol and route_len[a] > 1:
                route_idx[a] = (route_idx[a] + 1) % route_len[a]
                gx = routes[a, route_idx[a], 0] - pos[a, 0]
                gy = routes[a, route_idx[a], 1] - pos[a, 1]
                gd = math.sqrt(gx * gx + gy * gy)
            ex, ey = 0.0, 0.0
            if gd > 1e-9:
                ex, ey = gx / gd, gy / gd
            # driving force: relax toward the desired velocity
            fx = (v0[a] * ex - vel[a, 0]) / tau
            fy = (v0[a] * ey - vel[a, 1]) / tau
            sp = math.hypot(vel[a, 0], vel[a, 1])
            hx, hy = (vel[a, 0] / sp, vel[a, 1] / sp) if sp > 1e-9 else (ex, ey)
            # repulsion from other pedestrians and the robot (elliptical potential)
            for b in range(P + 1):
                if b == a:
                    continue
                if b < P:
                    bx, by, bvx, bvy, scale = pos[b, 0], pos[b, 1], vel[b, 0], vel[b, 1], 1.0
                else:
                    bx, by, bvx, bvy, scale = robot[0], robot[1], robot[2], robot[3], rscale
                rx, ry = pos[a, 0] - bx, pos[a, 1] - by
                r2 = rx * rx + ry * ry
                if r2 > ped_cut * ped_cut or r2 < 1e-18:
                    continue
                n1 = math.sqrt(r2)
                sx, sy = bvx * delta_t, bvy * delta_t
                qx, qy = rx - sx, ry - sy
                n2 = math.sqrt(qx * qx + qy * qy)
                sd = math.sqrt(sx * sx + sy * sy)
                bb = 0.5 * math.sqrt(max((n1 + n2) ** 2 - sd * sd, 1e-12))
                mag = scale * V0 / sigma * math.exp(-bb / sigma)
                k = (n1 + n2) / (4.0 * bb)
                gxv = k * (rx / n1 + (qx / n2 if n2 > 1e-9 else 0.0))
                gyv = k * (ry / n1 + (qy / n2 if n2 > 1e-9 else 0.0))
                px_, py_ = mag * gxv, mag * gyv
                # field of view: forces from behind are weakened
                fn = math.sqrt(px_ * px_ + py_ * py_)
                w = 1.0
                if fn > 1e-12 and -(hx * px_ + hy * py_) < fn * cosphi:
                    w = cfov
                fx += w * px_
                fy += w * py_
            # the robot also repels like an obstacle: exponential in the gap to its footprint
            if robot_wall > 0.0:
                dx, dy = pos[a, 0] - robot[0], pos[a, 1] - robot[1]
                dc = math.sqrt(dx * dx + dy * dy)
                gap = dc - robot[4] - radius
                if dc > 1e-9 and gap < wall_cut:
                    m = robot_wall * U0 / R * math.exp(-gap / R)
                    fx += m * dx / dc
                    fy += m * dy / dc
            # repulsion from walls and obstacles (nearest point of each)
            nearest = np.inf
            for k2 in range(nseg):
                x1, y1, x2, y2 = segs[k2, 0], segs[k2, 1], segs[k2, 2], segs[k2, 3]
                exs, eys = x2 - x1, y2 - y1
                ll = exs * exs + eys * eys
                t = 0.0
                if ll > 1e-18:
                    t = min(1.0, max(0.0, ((pos[a, 0] - x1) * exs + (pos[a, 1] - y1) * eys) / ll))
                dx, dy = pos[a, 0] - (x1 + t * exs), pos[a, 1] - (y1 + t * eys)
                d = math.sqrt(dx * dx + dy * dy)
                nearest = min(nearest, d)
                if d < 1e-9 or d > wall_cut:
                    continue
                m = U0 / R * math.exp(-(d - radius) / R)
                fx += m * dx / d
                fy += m * dy / d
            for k2 in range(ncirc):
                dx, dy = pos[a, 0] - circles[k2, 0], pos[a, 1] - circles[k2, 1]
                dc = math.sqrt(dx * dx + dy * dy)
                d = dc - circles[k2, 2]
                nearest = min(nearest, d)
                if dc < 1e-9 or d > wall_cut:
                    continue
                m = U0 / R * math.exp(-(d - radius) / R)
                fx += m * dx / dc
                fy += m * dy / dc
            f[a, 0] = fx
            f[a, 1] = fy
            near[a] = nearest
        for a in range(P):
            vx = vel[a, 0] + h * f[a, 0]
            vy = vel[a, 1] + h * f[a, 1]
            vmax = vmf * v0[a]
            s = math.sqrt(vx * vx + vy * vy)
            if s > vmax and s > 1e-12:
                vx, vy = vx * vmax / s, vy * vmax / s
            nx, ny = pos[a, 0] + h * vx, pos[a, 1] + h * vy
            # hard constraint: never inside a wall or obstacle (project back to the surface);
            # only needed when this step could reach a surface
            for _it in range(2 if near[a] < radius + h * vmax else 0):
                for k2 in range(nseg):
                    x1, y1, x2, y2 = segs[k2, 0], segs[k2, 1], segs[k2, 2], segs[k2, 3]
                    exs, eys = x2 - x1, y2 - y1
                    ll = exs * exs + eys * eys
                    t = 0.0
                    if ll > 1e-18:
                        t = min(1.0, max(0.0, ((nx - x1) * exs + (ny - y1) * eys) / ll))
                    cx, cy = x1 + t * exs, y1 + t * eys
                    dx, dy = nx - cx, ny - cy
                    d = math.sqrt(dx * dx + dy * dy)
                    if d < radius:
                        # push out along the side the pedestrian came from
                        ox, oy = pos[a, 0] - cx, pos[a, 1] - cy
                        od = math.sqrt(ox * ox + oy * oy)
                        if od > 1e-9:
                            nx, ny = cx + ox / od * radius, cy + oy / od * radius
                        elif d > 1e-9:
                            nx, ny = cx + dx / d * radius, cy + dy / d * radius
                for k2 in range(ncirc):
                    dx, dy = nx - circles[k2, 0], ny - circles[k2, 1]
                    dc = math.sqrt(dx * dx + dy * dy)
                    rr = circles[k2, 2] + radius
                    if dc < rr and dc > 1e-9:
                        nx, ny = circles[k2, 0] + dx / dc * rr, circles[k2, 1] + dy / dc * rr
            vel[a, 0] = (nx - pos[a, 0]) / h
            vel[a, 1] = (ny - pos[a, 1]) / h
            pos[a, 0] = nx
            pos[a, 1] = ny


@njit(cache=True, parallel=True)
def social_force_batch(
    pos: np.ndarray,
    vel: np.ndarray,
    v0: np.ndarray,
    npeds: np.ndarray,
    routes: np.ndarray,
    route_len: np.ndarray,
    route_idx: np.ndarray,
    radius: np.ndarray,
    segs: np.ndarray,
    nseg: np.ndarray,
    circles: np.ndarray,
    ncirc: np.ndarray,
    robot: np.ndarray,
    dt: float,
    params: np.ndarray,
) -> None:
    """:func:`social_force_step` for N envs (padded, ``npeds`` per env)."""
    for e in prange(pos.shape[0]):
        p = npeds[e]
        if p == 0:
            continue
        social_force_step(
            pos[e, :p],
            vel[e, :p],
            v0[e, :p],
            routes[e, :p],
            route_len[e, :p],
            route_idx[e, :p],
            radius[e],
            segs[e],
            nseg[e],
            circles[e],
            ncirc[e],
            robot[e],
            dt,
            params,
        )


@njit(cache=True, parallel=True)
def robot_step_batch(
    pose: np.ndarray,
    twist: np.ndarray,
    cmd: np.ndarray,
    limits: np.ndarray,
    dt: float,
    segs: np.ndarray,
    nseg: np.ndarray,
    circles: np.ndarray,
    ncirc: np.ndarray,
    peds: np.ndarray,
    npeds: np.ndarray,
    ped_r: np.ndarray,
    blocked: np.ndarray,
) -> None:
    """Robot part of a step for N envs, in place: limits, integration, refused translation on
    contact. limits = (v_min, v_max, w_max, a_max, alpha_max, radius)."""
    for e in prange(pose.shape[0]):
        v, w = limit_twist(
            twist[e, 0],
            twist[e, 1],
            cmd[e, 0],
            cmd[e, 1],
            limits[0],
            limits[1],
            limits[2],
            limits[3],
            limits[4],
            dt,
        )
        x, y, yaw = integrate(pose[e, 0], pose[e, 1], pose[e, 2], v, w, dt)
        ds, dd = clearance(
            x, y, segs[e], nseg[e], circles[e], ncirc[e], peds[e], npeds[e], ped_r[e]
        )
        b = min(ds, dd) < limits[5]
        if b:
            x, y, v = pose[e, 0], pose[e, 1], 0.0
        pose[e, 0], pose[e, 1], pose[e, 2] = x, y, yaw
        twist[e, 0], twist[e, 1] = v, w
        blocked[e] = b


@njit(cache=True)
def segment_clear(
    ax: float,
    ay: float,
    bx: float,
    by: float,
    step: float,
    radius: float,
    segs: np.ndarray,
    circles: np.ndarray,
) -> bool:
    """Whether a disc of ``radius`` [m] moves straight from (ax, ay) to (bx, by) touching no
    segment and no circle: its centre sampled at most ``step`` [m] apart (with step <= 2
    radius, a way into a solid crosses one of its outline's edges within half a step of a
    sample, so no inside test is needed)."""
    n = int(math.hypot(bx - ax, by - ay) / step) + 2
    for k in range(n):
        t = k / (n - 1)
        px, py = ax + t * (bx - ax), ay + t * (by - ay)
        for s in range(segs.shape[0]):
            x1, y1, x2, y2 = segs[s, 0], segs[s, 1], segs[s, 2], segs[s, 3]
            ex, ey = x2 - x1, y2 - y1
            ll = ex * ex + ey * ey
            u = 0.0 if ll <= 0 else min(1.0, max(0.0, ((px - x1) * ex + (py - y1) * ey) / ll))
            dx, dy = px - (x1 + u * ex), py - (y1 + u * ey)
            if dx * dx + dy * dy < radius * radius:
                return False
        for c in range(circles.shape[0]):
            if math.hypot(px - circles[c, 0], py - circles[c, 1]) - circles[c, 2] < radius:
                return False
    return True


@njit(cache=True)
def segments_clear(
    a: np.ndarray, b: np.ndarray, step: float, radius: float, segs: np.ndarray, circles: np.ndarray
) -> np.ndarray:
    """bool[k]: :func:`segment_clear` for each way from ``a`` float[k, 2] to ``b`` float[k, 2]."""
    out = np.empty(a.shape[0], np.bool_)
    for i in range(a.shape[0]):
        out[i] = segment_clear(a[i, 0], a[i, 1], b[i, 0], b[i, 1], step, radius, segs, circles)
    return out
