"""A progress watchdog over the learned low level: what a deployed robot does when its policy
keeps the robot busy without bringing it nearer its sub-goal.

The learned policy is deterministic when deployed, and in some places it dithers: at a narrow
door or between desks it turns in place, backs off and comes again, for tens of seconds, and the
safety filter downstream, which keeps it off the door jambs, makes that more likely (it stops the
pushes that would have got it through by touching). Like Nav2's progress checker, whose failure
starts the recovery behaviours, this watchdog notices that the robot has not come
``progress_m`` [m] nearer its sub-goal for ``window_s`` [s] and then lets the classical planner
(DWA with its detour, ``dwa:`` in ``config/lowlevel.yaml``) drive toward the same sub-goal for
``hold_s`` [s]; the learned policy then takes back, and the count starts afresh. A sub-goal that
moved more than ``new_subgoal`` [m] in the odometry frame (the high level chose another) starts
it afresh at once and hands back. The learned policy still sees every tick while the planner
drives (its frame history stays whole), so it takes back from where the robot is.

Off by default (``config/lowlevel.yaml``): its DWA scores in numpy
(:func:`zenav.policy.dwa.score_numpy`), so the learned policy's process loads no numba, and
while it drives, the control path's tail through the graph is some 14 ms against the 5 ms
target (docs/benchmarks.md). The report's rows with the safety filter run it, those without
it run the paper's system (what it buys: docs/results.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

from zenav.policy.dwa import ProgressClock, subgoal_in_odom


@dataclass(frozen=True)
class WatchdogConfig:
    """See the module docstring. enabled: off keeps the learned policy's commands untouched."""

    enabled: bool = False
    window_s: float = 8.0
    progress_m: float = 0.5
    hold_s: float = 10.0
    new_subgoal: float = 0.25

    def validate(self) -> None:
        if min(self.window_s, self.progress_m, self.hold_s, self.new_subgoal) <= 0:
            raise ValueError("window_s, progress_m, hold_s and new_subgoal must be positive")


class Observation(Protocol):
    """What the watchdog reads of a control tick (:class:`~zenav.policy.lowlevel.LowLevelObs`)."""

    @property
    def subgoal(self) -> tuple[float, float]: ...
    @property
    def pose(self) -> tuple[float, float, float]: ...
    @property
    def stamp(self) -> float: ...


class Fallback(Protocol):
    """The planner that drives while the watchdog has charge."""

    def act(self, obs: Any) -> tuple[float, float]: ...
    def reset(self) -> None: ...


class Watchdog:
    """``act(obs, cmd)``: the learned policy's command ``cmd`` for the tick ``obs``, or the
    fallback planner's while the watchdog has charge; ``handovers`` counts the hand-overs since
    the last reset."""

    def __init__(self, cfg: WatchdogConfig, fallback: Fallback) -> None:
        self.cfg = cfg
        self.fallback = fallback
        self.reset()

    def reset(self) -> None:
        #: since the sub-goal (odom frame) last came progress_m nearer
        self.clock = ProgressClock(self.cfg.progress_m, self.cfg.new_subgoal)
        self.until = -math.inf  # the fallback drives until this stamp [s]
        self.handovers = 0
        self.fallback.reset()

    def act(self, obs: Observation, cmd: tuple[float, float]) -> tuple[float, float]:
        cfg = self.cfg
        d, t = math.hypot(*obs.subgoal), obs.stamp
        if self.clock.update(subgoal_in_odom(obs.pose, obs.subgoal), d, t):
            self.until = -math.inf  # another sub-goal: the learned policy's at once
            self.fallback.reset()
        if t < self.until:
            return self.fallback.act(obs)
        if self.clock.idle(t) >= cfg.window_s:
            # hand over; when the fallback gives back, the count starts afresh from there
            self.until = t + cfg.hold_s
            self.clock.restart(d, self.until)
            self.handovers += 1
            self.fallback.reset()
            return self.fallback.act(obs)
        return cmd
