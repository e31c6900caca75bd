"""TurtleBot3 driver: a real ROS 2 robot on the zenav graph, no ROS installation needed.

Reads the robot's ``scan`` (sensor_msgs/LaserScan) and ``odom`` (nav_msgs/Odometry) CDR from
Zenoh, as zenoh-bridge-ros2dds or rmw_zenoh publish them (``mode``), and publishes one zenav tick
per scan: the scan and the newest odometry under the same seq (the controllers join by seq).
Safe commands (``cmd/safe``) go back as CDR geometry_msgs/Twist on ``cmd_vel``, within the
robot profile's limits (curvature kept). With no command for ``cmd_timeout_s`` the driver sends
a stop itself, and one more when it shuts down.
"""

from __future__ import annotations

import dataclasses
import time
import uuid
from dataclasses import dataclass
from typing import Literal

from zenav import keys
from zenav.msg import Odom, SafeTwist, Scan, Twist
from zenav.node import In, Out, Service, main
from zenav.ros2 import (
    LASER_SCAN,
    ODOMETRY,
    TWIST,
    odom_from_cdr,
    rmw_attachment,
    ros_key,
    scan_from_cdr,
    twist_to_cdr,
)
from zenav.sim.robot import load_robot


@dataclass(frozen=True)
class TurtleBot3Config:
    """mode: bridge (zenoh-bridge-ros2dds keys) or rmw_zenoh. distro: ROS 2 distribution.
    domain_id, ros_namespace: where the robot's topics live. scan_topic, odom_topic,
    cmd_vel_topic: its topic names. cmd_topic: the zenav command input. robot: its profile
    (config/robots/<robot>.yaml: velocity limits). cmd_timeout_s: stop when commands stop [s, wall]. poll_s: timer period [s]."""

    mode: Literal["bridge", "rmw_zenoh"] = "bridge"
    distro: str = "humble"
    domain_id: int = 0
    ros_namespace: str = ""
    scan_topic: str = "scan"
    odom_topic: str = "odom"
    cmd_vel_topic: str = "cmd_vel"
    cmd_topic: str = keys.CMD_SAFE
    robot: str = "turtlebot3_burger"
    cmd_timeout_s: float = 0.5
    poll_s: float = 0.05

    def validate(self) -> None:
        if self.cmd_timeout_s <= 0 or self.poll_s <= 0 or self.domain_id < 0:
            raise ValueError("cmd_timeout_s and poll_s must be positive, domain_id >= 0")

    def key(self, topic: str, typename: str) -> str:
        return ros_key(self.mode, topic, typename, self.domain_id, self.ros_namespace, self.distro)


class TurtleBot3Driver(Service[TurtleBot3Config]):
    """A TurtleBot3 (or any ROS 2 diff-drive robot with these three topics) as the graph's sim."""

    name = "turtlebot3"
    config_type = TurtleBot3Config

    @classmethod
    def ports(cls, cfg: TurtleBot3Config) -> tuple[list[In], list[Out]]:
        d = cfg.distro
        return (
            [
                In(
                    cfg.key(cfg.scan_topic, LASER_SCAN),
                    Scan,
                    "on_scan",
                    keep_last=True,
                    absolute=True,
                    decoder=lambda b: scan_from_cdr(b, 0, d),
                ),
                In(
                    cfg.key(cfg.odom_topic, ODOMETRY),
                    Odom,
                    "on_odom",
                    keep_last=True,
                    absolute=True,
                    decoder=lambda b: odom_from_cdr(b, 0, d),
                ),
                In(cfg.cmd_topic, SafeTwist, "on_cmd"),
            ],
            [
                Out(keys.SCAN, Scan),
                Out(keys.ODOM, Odom),
                Out(cfg.key(cfg.cmd_vel_topic, TWIST), Twist, absolute=True, raw=True),
            ],
        )

    def setup(self) -> None:
        self.profile = load_robot(self.cfg.robot)
        self.cmd_vel = self.cfg.key(self.cfg.cmd_vel_topic, TWIST)
        self.gid = uuid.uuid4().bytes
        self.tick = 0
        self.sent = 0
        self.odom: Odom | None = None
        self._last_cmd_wall = time.monotonic()
        self._stopped = True
        self.every(self.cfg.poll_s, self._deadman)

    def teardown(self) -> None:
        self._send(0.0, 0.0)

    def on_odom(self, m: Odom) -> None:
        self.odom = m

    def on_scan(self, m: Scan) -> None:
        if self.odom is None:
            self.note_error(self.cfg.scan_topic, "no_odom", "scan before any odometry: skipped")
            return
        self.tick += 1
        self.publish(keys.ODOM, dataclasses.replace(self.odom, seq=self.tick))
        self.publish(keys.SCAN, dataclasses.replace(m, seq=self.tick))

    def on_cmd(self, m: SafeTwist) -> None:
        self._last_cmd_wall = time.monotonic()
        self._send(m.v, m.w)
        self._stopped = m.v == 0.0 and m.w == 0.0

    def _send(self, v: float, w: float) -> None:
        v, w = self.profile.clamp(v, w)
        self.sent += 1
        att = None
        if self.cfg.mode == "rmw_zenoh":
            att = rmw_attachment(self.sent, time.time_ns(), self.gid)
        self.publish_raw(self.cmd_vel, twist_to_cdr(v, w, self.cfg.distro), att)

    def _deadman(self) -> None:
        if self._stopped or time.monotonic() - self._last_cmd_wall < self.cfg.cmd_timeout_s:
            return
        self._send(0.0, 0.0)
        self._stopped = True
        self.note_error(
            self.cfg.cmd_topic, "stale", f"no command for {self.cfg.cmd_timeout_s} s: stopped"
        )


SERVICE = TurtleBot3Driver

if __name__ == "__main__":
    raise SystemExit(main(TurtleBot3Driver))
