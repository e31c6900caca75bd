"""Bus seam and service runtime over the in-memory bus (no processes, no Zenoh)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from zenav import keys
from zenav.bus import MemoryBus, key_matches
from zenav.msg import Odom, ServiceStatus, Twist, decode, encode
from zenav.node import In, Out, Service


@dataclass(frozen=True)
class EchoConfig:
    gain: float = 2.0


class Echo(Service[EchoConfig]):
    """Scales odometry speed into a twist: a minimal service for runtime tests."""

    name = "echo"
    config_type = EchoConfig

    @classmethod
    def ports(cls, cfg: EchoConfig):  # type: ignore[no-untyped-def]
        return [In(keys.ODOM, Odom, "on_odom")], [Out(keys.CMD_RAW, Twist)]

    def on_odom(self, o: Odom) -> None:
        self.publish(keys.CMD_RAW, Twist(v=self.cfg.gain * o.v, w=o.w, stamp=o.stamp, seq=o.seq))


def test_key_matching() -> None:
    assert key_matches("zenav/*/alive/*", "zenav/tb3/alive/sim")
    assert key_matches("zenav/tb3/**", "zenav/tb3/perception/lomap")
    assert key_matches("zenav/tb3/**", "zenav/tb3")
    assert not key_matches("zenav/*/alive/*", "zenav/tb3/alive/sim/x")
    assert not key_matches("zenav/tb3/scan", "zenav/tb4/scan")


def test_service_handles_good_and_counts_bad_payloads() -> None:
    bus = MemoryBus()
    out: list[Twist] = []
    bus.subscribe(keys.key("tb3", keys.CMD_RAW), lambda k, p: out.append(decode(p, Twist)))
    svc = Echo(EchoConfig(gain=3.0), bus)
    assert bus.alive(keys.alive_all("tb3")) == [keys.alive("tb3", "echo")]
    odom_key = keys.key("tb3", keys.ODOM)
    bus.put(odom_key, encode(Odom(x=0, y=0, yaw=0, v=0.5, w=0.1, stamp=1.0, seq=7)))
    bus.put(odom_key, b"\x00garbage")
    bus.put(odom_key, encode(Twist(v=1, w=0, stamp=0, seq=0)))  # wrong type on the key
    bus.put(odom_key, encode(Odom(x=0, y=0, yaw=0, v=0.2, w=0.0, stamp=1.1, seq=8)))
    assert svc.spin_pending() == 4
    assert [t.seq for t in out] == [7, 8]
    assert np.isclose(out[0].v, 1.5)
    assert svc.counters.dropped == 2 and svc.counters.received == 4
    status: list[ServiceStatus] = []
    bus.subscribe(keys.status("tb3", "echo"), lambda k, p: status.append(decode(p, ServiceStatus)))
    svc.publish_status()
    assert status[-1].dropped == 2 and status[-1].published == 2 and "odom" in status[-1].last_error
    svc.close()
    assert bus.alive(keys.alive_all("tb3")) == []


def test_undeclared_output_is_a_programming_error() -> None:
    import pytest

    from zenav.errors import ZenavError

    svc = Echo(EchoConfig(), MemoryBus())
    with pytest.raises(ZenavError, match="not a declared output"):
        svc.publish("cmd/safe", Twist(v=0, w=0, stamp=0, seq=0))


def test_local_zenoh_bus_delivers_in_order_on_the_putting_thread(endpoint: str) -> None:
    """A composed process's bus: its own subscribers get each put once, before put returns,
    on the putting thread; another session's puts still arrive; undeclaring stops both."""
    import threading
    import time

    from zenav.bus.zenoh_bus import ZenohBus, zenoh_config

    got: list[tuple[str, bytes, str]] = []
    remote = threading.Event()

    def cb(key: str, payload: bytes) -> None:
        got.append((key, payload, threading.current_thread().name))
        if payload == b"remote":
            remote.set()

    with (
        ZenohBus(zenoh_config(listen=[endpoint]), local=True) as bus,
        ZenohBus(zenoh_config(connect=[endpoint], listen=[])) as other,
    ):
        sub = bus.subscribe("zenav/t/*", cb)
        bus.put("zenav/t/a", b"1")
        bus.put("zenav/t/b", b"2")
        bus.put("zenav/u/a", b"3")  # matches no subscription
        me = threading.current_thread().name
        assert got == [("zenav/t/a", b"1", me), ("zenav/t/b", b"2", me)]
        deadline = time.monotonic() + 10
        while not remote.is_set() and time.monotonic() < deadline:
            other.put("zenav/t/c", b"remote")  # until the sessions have met
            remote.wait(0.2)
        assert remote.is_set() and got[2][2] != me
        time.sleep(0.3)  # a duplicate of a local put would have come by now
        assert [p for _, p, _ in got].count(b"1") == 1
        sub.undeclare()
        n = len(got)
        bus.put("zenav/t/a", b"4")
        assert len(got) == n


def test_idle_work_waits_for_waiting_events() -> None:
    """when_idle work runs only once no event is waiting: the events queued first go first."""
    bus = MemoryBus()
    order: list[str] = []

    class Idle(Service[EchoConfig]):
        name = "idle"
        config_type = EchoConfig

        @classmethod
        def ports(cls, cfg: EchoConfig):  # type: ignore[no-untyped-def]
            return [In("odom", Odom, "on_odom")], []

        def on_odom(self, m: Odom) -> None:
            order.append(f"odom {m.seq}")
            if m.seq == 0:
                self.when_idle(lambda: order.append("idle"))

    svc = Idle(EchoConfig(), bus, "t")
    for k in range(3):
        bus.put(
            keys.key("t", "odom"), encode(Odom(x=0, y=0, yaw=0, v=0, w=0, stamp=0.1 * k, seq=k))
        )
    assert svc.spin_pending() == 4
    assert order == ["odom 0", "odom 1", "odom 2", "idle"]
