"""Safety filter service: cmd/raw -> cmd/safe, between the controller and the wheels.

The scan's half of the work (clustering, tracking) is done when a scan and its odometry are in,
while perception and the planners work on the same scan; the command then only meets the zones.
Lockstep: joins scan and odometry by seq, then the command of that tick. Real time: each scan is
taken with the latest odometry, each command filtered against the latest scan so taken (stale
inputs stop the robot, with the reason), and a dead-man timer publishes a stop when commands
stop arriving for ``cmd_timeout_s``. Every intervention is published on ``safety/event`` and
counted.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from zenav import keys
from zenav.msg import Odom, SafeTwist, SafetyEvent, Scan, Twist
from zenav.node import In, Out, SeqJoin, Service, main
from zenav.perception.core import adapt_scan_msg, load_perception_config
from zenav.safety.core import SafetyFilter, Verdict, guarding, load_safety_config
from zenav.sim.robot import load_robot


@dataclass(frozen=True)
class SafetyServiceConfig:
    """safety / perception: core config files. robot: the robot the filter guards
    (config/robots/<robot>.yaml: its limits, footprint and lidar's minimum range in place of
    the safety config's; empty: the safety config's robot). mode: lockstep or realtime.
    cmd_in / cmd_out: topics. cmd_timeout_s: real-time dead-man: no command for this long
    (wall) -> stop [s]. poll_s: timer period [s]."""

    safety: str = "config/safety.yaml"
    perception: str = "config/perception.yaml"
    robot: str = ""
    mode: Literal["lockstep", "realtime"] = "lockstep"
    cmd_in: str = keys.CMD_RAW
    cmd_out: str = keys.CMD_SAFE
    cmd_timeout_s: float = 0.5
    poll_s: float = 0.05


@dataclass(frozen=True)
class Observed:
    """One scan taken by the filter (:meth:`SafetyFilter.prepare`) at its odometry's pose."""

    seq: int
    static: np.ndarray  # its static returns, float[n, 2] (odom frame)
    moving: np.ndarray
    pose: tuple[float, float, float]
    twist: tuple[float, float]  # the odometry's (v [m/s], w [rad/s])
    scan_stamp: float
    odom_stamp: float


#: The join slot of the prepared scan (not a topic).
_OBSERVED = "observed"


class SafetyService(Service[SafetyServiceConfig]):
    """Safety filter: speed suppression against predicted contacts; stops on stale inputs."""

    name = "safety"
    config_type = SafetyServiceConfig

    @classmethod
    def ports(cls, cfg: SafetyServiceConfig) -> tuple[list[In], list[Out]]:
        rt = cfg.mode == "realtime"
        return (
            [
                In(cfg.cmd_in, Twist, "on_cmd", keep_last=rt),
                In(keys.SCAN, Scan, "on_scan", keep_last=rt),
                In(keys.ODOM, Odom, "on_odom", keep_last=rt),
            ],
            [Out(cfg.cmd_out, SafeTwist), Out(keys.SAFETY_EVENT, SafetyEvent)],
        )

    def setup(self) -> None:
        cfg = load_safety_config(self.cfg.safety)
        self.pcfg = load_perception_config(self.cfg.perception)
        if self.cfg.robot:
            cfg, self.pcfg = guarding(cfg, self.pcfg, load_robot(self.cfg.robot))
        self.core = SafetyFilter(cfg)
        self.angles = self.pcfg.angles()
        self.inputs = SeqJoin([keys.SCAN, keys.ODOM])
        self.join = SeqJoin([self.cfg.cmd_in, _OBSERVED])
        self.scan: Scan | None = None
        self.odom: Odom | None = None
        self.observed: Observed | None = None  # real time: the latest scan taken
        self._last_cmd_wall = time.monotonic()
        self._deadman_sent = False
        if self.cfg.mode == "realtime":
            self.every(self.cfg.poll_s, self._deadman)

    def on_scan(self, m: Scan) -> None:
        self.scan = m
        if self.cfg.mode == "lockstep":
            self._observe(self.inputs.add(keys.SCAN, m))
        elif self.odom is not None:
            self.observed = self._take(m, self.odom)

    def on_odom(self, m: Odom) -> None:
        self.odom = m
        if self.cfg.mode == "lockstep":
            self._observe(self.inputs.add(keys.ODOM, m))

    def on_cmd(self, m: Twist) -> None:
        self._last_cmd_wall = time.monotonic()
        self._deadman_sent = False
        if self.cfg.mode == "lockstep":
            self._lockstep(self.join.add(self.cfg.cmd_in, m))
        else:
            # against the latest scan taken, from the newest pose (the returns are in the odom
            # frame); with nothing taken yet the core names what is missing and stops
            o, od = self.observed, self.odom
            v = self.core.decide(
                m.v,
                m.w,
                m.stamp,
                (od.x, od.y, od.yaw) if od else None,
                (o.static, o.moving) if o else None,
                self.scan.stamp if self.scan else None,
                od.stamp if od else None,
                (od.v, od.w) if od else (0.0, 0.0),
            )
            self._send(v, m.stamp, m.seq)

    def _take(self, scan: Scan, odom: Odom) -> Observed:
        ranges, _ = adapt_scan_msg(scan, self.pcfg)
        pose = (odom.x, odom.y, odom.yaw)
        static, moving = self.core.prepare(ranges, self.angles, pose, scan.stamp)
        return Observed(scan.seq, static, moving, pose, (odom.v, odom.w), scan.stamp, odom.stamp)

    def _observe(self, got: dict[str, Any] | None) -> None:
        if got is not None:
            self._lockstep(self.join.add(_OBSERVED, self._take(got[keys.SCAN], got[keys.ODOM])))

    def _lockstep(self, got: dict[str, Any] | None) -> None:
        if got is None:
            return
        cmd: Twist = got[self.cfg.cmd_in]
        o: Observed = got[_OBSERVED]
        v = self.core.decide(
            cmd.v,
            cmd.w,
            cmd.stamp,
            o.pose,
            (o.static, o.moving),
            o.scan_stamp,
            o.odom_stamp,
            o.twist,
        )
        self._send(v, cmd.stamp, cmd.seq)

    def _send(self, v: Verdict, stamp: float, seq: int) -> None:
        self.publish(
            self.cfg.cmd_out,
            SafeTwist(v=v.v, w=v.w, factor=v.factor, reason=v.reason, stamp=stamp, seq=seq),
        )
        if v.intervened:
            ttc = v.ttc if v.ttc != float("inf") else -1.0
            self.publish(
                keys.SAFETY_EVENT,
                SafetyEvent(
                    kind=v.kind,
                    factor=v.factor,
                    ttc=ttc,
                    reason=v.reason,
                    count=self.core.interventions,
                    stamp=stamp,
                    seq=seq,
                ),
            )

    def _deadman(self) -> None:
        if self._deadman_sent or time.monotonic() - self._last_cmd_wall < self.cfg.cmd_timeout_s:
            return
        self.core.interventions += 1
        stamp = self.odom.stamp if self.odom else 0.0
        seq = self.odom.seq if self.odom else 0
        self._send(
            Verdict(0.0, 0.0, 0.0, "stale", -1.0, f"no command for {self.cfg.cmd_timeout_s} s"),
            stamp,
            seq,
        )
        self._deadman_sent = True


SERVICE = SafetyService

if __name__ == "__main__":
    raise SystemExit(main(SafetyService))
