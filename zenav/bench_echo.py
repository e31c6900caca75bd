"""The echo service of ``zenav bench latency``: every scan on ``ping`` back on ``pong``,
through the service runtime (decode, the service's queue and loop, encode, publish), so that a
hop through the runtime can be timed beside a bare Zenoh hop."""

from __future__ import annotations

from dataclasses import dataclass

from zenav.msg import Scan
from zenav.node import In, Out, Service, main


@dataclass(frozen=True)
class EchoConfig:
    """ping: the input topic; pong: the output topic (both under the namespace)."""

    ping: str = "bench/ping"
    pong: str = "bench/pong"


class Echo(Service[EchoConfig]):
    name = "echo"
    config_type = EchoConfig

    @classmethod
    def ports(cls, cfg: EchoConfig) -> tuple[list[In], list[Out]]:
        return [In(cfg.ping, Scan, "on_scan")], [Out(cfg.pong, Scan)]

    def on_scan(self, scan: Scan) -> None:
        self.publish(self.cfg.pong, scan)


SERVICE = Echo

if __name__ == "__main__":
    raise SystemExit(main(Echo))
