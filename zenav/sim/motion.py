"""The kinematics both sim backends use, on the numba kernels: angle wrapping, the profile's
velocity and acceleration limits, exact unicycle motion."""

from __future__ import annotations

from zenav.sim import kernels
from zenav.sim.robot import RobotProfile


def wrap(a: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return float(kernels.wrap_angle(float(a)))


def limit_twist(
    profile: RobotProfile, v: float, w: float, v_cmd: float, w_cmd: float, dt: float
) -> tuple[float, float]:
    """Apply the profile's velocity and acceleration limits: the twist reached after ``dt`` [s]."""
    return kernels.limit_twist(
        v,
        w,
        v_cmd,
        w_cmd,
        profile.v_min,
        profile.v_max,
        profile.w_max,
        profile.a_max,
        profile.alpha_max,
        dt,
    )


def integrate(
    x: float, y: float, yaw: float, v: float, w: float, dt: float
) -> tuple[float, float, float]:
    """Exact unicycle motion over ``dt`` [s] at constant (v, w): the new pose."""
    return kernels.integrate(x, y, yaw, v, w, dt)
