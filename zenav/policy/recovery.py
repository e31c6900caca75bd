"""Recovery from being pinned: what a deployed robot does when its policy keeps pushing into
an obstacle it touches.

A learned policy is deterministic when deployed: if it commands forward motion into an
obstacle the robot touches, the wheels stall and the next observation is the same, so it
pushes forever (seen on the test site, a robot that clipped a cone while turning toward its
goal). Like Nav2's recovery behaviours (spin, back up), this supervisor notices the stall and
turns the robot in place toward the freer side until the way ahead is clear, then hands
control back. It never drives into anything: it only rotates, which a round robot can always do.

Stall: the policy commanded at least ``min_command`` [m/s] while odometry read below
``stall_speed`` [m/s] and the nearest return was within ``contact_range`` [m] (lidar at the
centre), for ``stall_ticks`` ticks in a row. The range covers touching and also being held
still just short of an obstacle by the safety filter downstream, which this supervisor does
not see: either way the wheels do not follow the command, and a policy facing the same
observation keeps asking for the same thing (robot and filter held each other for the rest of
the episode on the test site until the range covered the filter's stop zone). Clear: no return
within ``clear_range`` [m] in the ``clear_half_angle`` [rad] cone ahead (a round robot is blocked
going forward only by what touches it within 90 degrees of its heading), or ``max_ticks`` spent
turning.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RecoveryConfig:
    """See the module docstring. enabled: off keeps the policy's commands untouched."""

    enabled: bool = True
    stall_ticks: int = 5
    min_command: float = 0.1
    stall_speed: float = 0.02
    contact_range: float = 0.6
    clear_range: float = 0.65
    clear_half_angle: float = 1.65
    turn_speed: float = 1.0
    max_ticks: int = 40


class Recovery:
    """Wraps a policy's command: ``filter(cmd, v_odom, pooled, bearings)`` -> command."""

    def __init__(self, cfg: RecoveryConfig, bearings: np.ndarray) -> None:
        self.cfg = cfg
        self.bearings = np.asarray(bearings, np.float64)
        self.reset()

    def reset(self) -> None:
        self.stalled = 0
        self.turning = 0
        self.direction = 1.0
        self.count = 0

    def filter(
        self, cmd: tuple[float, float], v_odom: float, pooled: np.ndarray
    ) -> tuple[float, float]:
        c = self.cfg
        if not c.enabled:
            return cmd
        r = np.asarray(pooled, np.float64)
        if self.turning:
            ahead = np.abs(self.bearings) <= c.clear_half_angle
            self.turning -= 1
            if self.turning == 0 or r[ahead].min() > c.clear_range:
                self.turning = 0
                return cmd
            return 0.0, self.direction * c.turn_speed
        pushing = cmd[0] >= c.min_command and abs(v_odom) < c.stall_speed
        self.stalled = self.stalled + 1 if pushing and r.min() <= c.contact_range else 0
        if self.stalled >= c.stall_ticks:
            self.stalled = 0
            self.turning = c.max_ticks
            self.count += 1
            # turn away from the touching side: toward the half with more room
            left = r[self.bearings > 0].min()
            right = r[self.bearings < 0].min()
            nearest = float(self.bearings[int(np.argmin(r))])
            self.direction = (
                -math.copysign(1.0, nearest)
                if abs(left - right) < 1e-6
                else (1.0 if left > right else -1.0)
            )
            return 0.0, self.direction * c.turn_speed
        return cmd
