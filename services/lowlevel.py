"""Low-level controller service: (scan or obstacles, odom) of a tick and a sub-goal -> (v, w).

The motion policy is chosen by name in config (``dwa`` reads the scan; learned policies read
the obstacle encoding: from perception, or, when they read the scan anyway for the crowd
switch, encoded from the scan here with perception's own functions, so that the control path
does not wait a hop for perception). Lockstep: the tick's sensors and its own sub-goal, joined
by seq, as in-process evaluation runs them. Real time: each tick's sensors with the newest
sub-goal, whatever tick it answered, so the command does not wait for the high level; a
sub-goal older than ``subgoal_max_age_s`` (or none yet) gives a stop command, as does an
inactive sub-goal or a degraded scan; and the crowd switch looks at each tick's scan once the
tick's command is out, so that the command reads it a tick behind. A new goal, or ticks
starting over (a new episode), resets the policy's frame history.
"""

from __future__ import annotations

import contextlib
import dataclasses
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from zenav import keys
from zenav.msg import Obstacles, Odom, Scan, Subgoal, Twist
from zenav.node import In, Out, SeqJoin, Service, main
from zenav.perception.core import adapt_scan_msg, load_perception_config, min_pool, obstacle_list
from zenav.policy.lowlevel import (
    LowLevelConfig,
    LowLevelObs,
    load_lowlevel_config,
    make_motion_policy,
    reads_obstacles,
    reads_scan,
    subgoal_in_robot_frame,
)


@dataclass(frozen=True)
class LowLevelServiceConfig:
    """lowlevel / perception: core config files. policy: overrides the core's motion policy
    when not empty. cmd_topic: output (cmd/raw, the safety filter's input). mode: lockstep (a
    tick waits for its own sub-goal) or realtime (the newest sub-goal). subgoal_max_age_s:
    real time: stop when the newest sub-goal answered a tick this much older (sensor clock)
    than the one being acted on, or a younger one [s] (the high level stopped, or another
    episode's)."""

    lowlevel: str = "config/lowlevel.yaml"
    perception: str = "config/perception.yaml"
    policy: str = ""
    cmd_topic: str = keys.CMD_RAW
    mode: Literal["lockstep", "realtime"] = "lockstep"
    subgoal_max_age_s: float = 0.5

    def validate(self) -> None:
        if self.subgoal_max_age_s <= 0:
            raise ValueError("subgoal_max_age_s must be positive")


class LowLevelService(Service[LowLevelServiceConfig]):
    """Low-level controller: a motion policy from sub-goal, obstacles and odometry."""

    name = "lowlevel"
    config_type = LowLevelServiceConfig

    @classmethod
    def _lowlevel(cls, cfg: LowLevelServiceConfig) -> LowLevelConfig:
        lcfg = load_lowlevel_config(cfg.lowlevel)
        return dataclasses.replace(lcfg, policy=cfg.policy) if cfg.policy else lcfg

    @classmethod
    def _sensors(cls, lcfg: LowLevelConfig) -> list[str]:
        return [keys.OBSTACLES] * reads_obstacles(lcfg) + [keys.SCAN] * reads_scan(lcfg)

    @classmethod
    def ports(cls, cfg: LowLevelServiceConfig) -> tuple[list[In], list[Out]]:
        rt = cfg.mode == "realtime"  # when behind, only the newest of each
        sensors = {
            keys.OBSTACLES: In(keys.OBSTACLES, Obstacles, "on_obstacles", keep_last=rt),
            keys.SCAN: In(keys.SCAN, Scan, "on_scan", keep_last=rt),
        }
        ins = [sensors[k] for k in cls._sensors(cls._lowlevel(cfg))]
        return [
            *ins,
            In(keys.ODOM, Odom, "on_odom", keep_last=rt),
            In(keys.SUBGOAL, Subgoal, "on_subgoal", keep_last=rt),
        ], [Out(cfg.cmd_topic, Twist)]

    def setup(self) -> None:
        lcfg = self._lowlevel(self.cfg)
        self.pcfg = load_perception_config(self.cfg.perception)
        self.policy = make_motion_policy(lcfg, self.pcfg)
        self.sensors = self._sensors(lcfg)
        self.lockstep = self.cfg.mode == "lockstep"
        # real time: the command first, then the crowd switch's look at the tick's scan (the
        # free-space test, half the policy's work a tick or more): the switch runs a tick behind
        self.policy.switch_behind = not self.lockstep
        self.join = SeqJoin([*self.sensors, keys.ODOM] + [keys.SUBGOAL] * self.lockstep)
        self.subgoal: Subgoal | None = None  # real time: the newest
        self._episode: tuple[int, int] = (-1, -1)  # (goal id, last seq)
        # a policy that reads the scan may take its share of a tick as soon as scan and
        # odometry are in, while the obstacle encoding is still on its way (the crowd switch)
        self.early = SeqJoin([keys.SCAN, keys.ODOM]) if keys.SCAN in self.sensors else None
        self._ranges: tuple[int, np.ndarray, float] | None = None  # (seq, ranges, invalid)

    def on_scan(self, m: Scan) -> None:
        self._early(keys.SCAN, m)
        self._tick(self.join.add(keys.SCAN, m))

    def on_obstacles(self, m: Obstacles) -> None:
        self._tick(self.join.add(keys.OBSTACLES, m))

    def on_odom(self, m: Odom) -> None:
        self._early(keys.ODOM, m)
        self._tick(self.join.add(keys.ODOM, m))

    def _early(self, topic: str, m: Scan | Odom) -> None:
        """Scan and odometry of a tick both in (before the tick's join, which needs them
        too): the policy's early share of the tick."""
        if self.early is None or (got := self.early.add(topic, m)) is None:
            return
        scan: Scan = got[keys.SCAN]
        odom: Odom = got[keys.ODOM]
        ranges, invalid = adapt_scan_msg(scan, self.pcfg)
        self._ranges = (scan.seq, ranges, invalid)
        if self.policy.switch_behind:
            self.when_idle(lambda: self._prepare(ranges, odom))  # after the tick's command
        else:
            self._prepare(ranges, odom)

    def _prepare(self, ranges: np.ndarray, odom: Odom) -> None:
        # bad input: the tick itself reports it (lockstep: act updates the switch then)
        with contextlib.suppress(ValueError):
            self.policy.prepare(ranges, (odom.x, odom.y, odom.yaw), odom.stamp)

    def on_subgoal(self, m: Subgoal) -> None:
        if self.lockstep:
            self._tick(self.join.add(keys.SUBGOAL, m))
        else:
            self.subgoal = m

    def _newest_subgoal(self, odom: Odom) -> Subgoal | None:
        """Real time: the newest sub-goal, unless none has come or it is out of date."""
        sub = self.subgoal
        if sub is not None and abs(odom.stamp - sub.stamp) > self.cfg.subgoal_max_age_s:
            self.note_error(
                keys.SUBGOAL,
                "stale",
                f"tick {odom.seq}: the newest sub-goal answered the tick of {sub.stamp:.2f} s, "
                f"{odom.stamp - sub.stamp:+.2f} s from this one (limit "
                f"{self.cfg.subgoal_max_age_s} s), stopping",
            )
            return None
        return sub

    def _tick(self, got: dict[str, Any] | None) -> None:
        if got is None:
            return
        odom: Odom = got[keys.ODOM]
        sub = got[keys.SUBGOAL] if self.lockstep else self._newest_subgoal(odom)
        if sub is None:  # real time, nothing to drive to: stand still
            self.publish(self.cfg.cmd_topic, Twist(v=0.0, w=0.0, stamp=odom.stamp, seq=odom.seq))
            return
        goal_id, last_seq = self._episode
        if sub.goal_id != goal_id or odom.seq <= last_seq:
            self.policy.reset()  # a new goal or a new episode: no history from the last one
        self._episode = (sub.goal_id, odom.seq)
        v = w = 0.0
        ranges = np.zeros(0, np.float32)
        degraded = ""  # the input whose scan is degraded
        if keys.SCAN in got:
            scan: Scan = got[keys.SCAN]
            if self._ranges is not None and self._ranges[0] == scan.seq:
                _, ranges, invalid = self._ranges  # adapted already, for the early share
            else:
                ranges, invalid = adapt_scan_msg(scan, self.pcfg)
            degraded = keys.SCAN if invalid > self.pcfg.max_invalid_fraction else ""
        if keys.OBSTACLES in got:
            obs: Obstacles = got[keys.OBSTACLES]
            pooled, points = obs.pooled, obs.points
            degraded = degraded or (keys.OBSTACLES if obs.degraded else "")
        else:
            pooled, bearings = min_pool(ranges, self.pcfg)
            points = obstacle_list(pooled, bearings, self.pcfg)
        if degraded:
            self.note_error(degraded, "degraded", f"tick {odom.seq}: degraded scan, stopping")
        elif sub.active:
            rel = subgoal_in_robot_frame((odom.x, odom.y, odom.yaw), sub.x, sub.y)
            try:
                pose = (odom.x, odom.y, odom.yaw)
                o = LowLevelObs(ranges, pooled, points, odom.v, odom.w, rel, pose, odom.stamp)
                v, w = self.policy.act(o)
            except ValueError as e:  # garbage in: stop, say why
                self.note_error(
                    ", ".join(self.sensors), "bad_input", f"tick {odom.seq}: {e}, stopping"
                )
                v = w = 0.0
        self.publish(self.cfg.cmd_topic, Twist(v=v, w=w, stamp=odom.stamp, seq=odom.seq))


SERVICE = LowLevelService

if __name__ == "__main__":
    raise SystemExit(main(LowLevelService))
