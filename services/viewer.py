"""Viewer service: a Foxglove WebSocket server showing the robot live (optional in any graph).

Open Foxglove (app or web) and connect to ``ws://HOST:PORT``. It shows the scan, the robot and
its footprint, the LOMap, the allowed sub-goal sectors, the sub-goal, the path so far,
pedestrians (in simulation) and safety interventions. The data path is
:func:`zenav.viz.frames.frame_data`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from zenav import keys
from zenav.msg import LoMap, Odom, SafetyEvent, Scan, SimTruth, Subgoal
from zenav.node import In, Out, Service, main
from zenav.perception.core import load_perception_config
from zenav.viz.frames import ViewerState, frame_data, to_foxglove


@dataclass(frozen=True)
class ViewerServiceConfig:
    """host, port: the WebSocket server. rate_hz: frames sent per second. perception: config
    (sector geometry). robot_radius: drawn footprint [m]. sdk_log_level: the level from which
    the Foxglove SDK's own log lines reach Python logging (CRITICAL: none; they are forwarded
    from its threads, which then wait for the interpreter lock, and a server stopping while
    one waits can hang)."""

    host: str = "127.0.0.1"
    port: int = 8765
    rate_hz: float = 10.0
    perception: str = "config/perception.yaml"
    robot_radius: float = 0.2
    sdk_log_level: str = "CRITICAL"


class ViewerService(Service[ViewerServiceConfig]):
    """Viewer: live Foxglove view of the robot, its scan, LOMap, sub-goals and pedestrians."""

    name = "viewer"
    config_type = ViewerServiceConfig

    @classmethod
    def ports(cls, cfg: ViewerServiceConfig) -> tuple[list[In], list[Out]]:
        return [
            In(t, m, "on_msg", keep_last=True)
            for t, m in (
                (keys.SCAN, Scan),
                (keys.ODOM, Odom),
                (keys.LOMAP, LoMap),
                (keys.SUBGOAL, Subgoal),
                (keys.SIM_TRUTH, SimTruth),
                (keys.SAFETY_EVENT, SafetyEvent),
            )
        ], []

    def setup(self) -> None:
        import foxglove

        self.pcfg = load_perception_config(self.cfg.perception)
        self.state = ViewerState()
        foxglove.set_log_level(self.cfg.sdk_log_level)  # before any sink: only then it holds
        self.server = foxglove.start_server(name="zenav", host=self.cfg.host, port=self.cfg.port)
        self.channels: dict[str, Any] = {}
        self.log.info("Foxglove WebSocket server on ws://%s:%d", self.cfg.host, self.server.port)
        self.every(1.0 / self.cfg.rate_hz, self._send)

    def on_msg(self, msg: Any) -> None:
        self.state.update(msg)

    def _send(self) -> None:
        import foxglove.channels as ch

        kinds = {
            "/scan": ch.LaserScanChannel,
            "/tf": ch.FrameTransformChannel,
            "/lomap": ch.GridChannel,
            "/scene": ch.SceneUpdateChannel,
        }
        for topic, msg in to_foxglove(
            frame_data(self.state, self.pcfg, self.cfg.robot_radius)
        ).items():
            c: Any = self.channels.get(topic)
            if c is None:
                c = self.channels[topic] = kinds[topic](topic)
            c.log(msg)

    def teardown(self) -> None:
        self.server.stop()


SERVICE = ViewerService

if __name__ == "__main__":
    raise SystemExit(main(ViewerService))
