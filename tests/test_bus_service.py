"""Bus seam and service runtime over the in-memory bus (no processes, no Zenoh)."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from zenav import keys
from zenav.bus import MemoryBus, key_matches
from zenav.msg import Odom, ServiceStatus, Twist, decode, encode
from zenav.node import In, Out, Service
from zenav.trace import (
    TRACE_ENV,
    TRACE_EVENTS_ENV,
    Trace,
    origins,
    read_traces,
    timeline,
    timeline_table,
)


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


def test_work_put_off_runs_once_from_the_loop_in_due_order() -> None:
    """``after`` runs its work once, from the loop, the soonest due first; work not yet due
    waits (an hour never comes in a test), and periodic timers go on beside it."""
    bus = MemoryBus()
    svc = Echo(EchoConfig(), bus)
    order: list[str] = []
    svc.after(3600.0, lambda: order.append("an hour on"))
    svc.after(0.0, lambda: order.append("second"))
    svc.after(-1.0, lambda: order.append("first"))
    assert order == []  # nothing runs outside the loop
    for _ in range(3):
        svc.spin_once(0.0)
    assert order == ["first", "second"]


def test_traced_service_stamps_each_message_and_writes_its_trace_on_close(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """With $ZENAV_TRACE set, a service records when each message reached it, when its handler
    began and ended, and when it published, by the message's seq; a payload that does not
    decode leaves no event; the trace is written whole when the service closes."""
    monkeypatch.setenv(TRACE_ENV, str(tmp_path))
    bus = MemoryBus()
    svc = Echo(EchoConfig(), bus)
    odom_key = keys.key("tb3", keys.ODOM)
    bus.put(odom_key, encode(Odom(x=0, y=0, yaw=0, v=0.5, w=0.1, stamp=1.0, seq=7)))
    bus.put(odom_key, b"\x00garbage")
    bus.put(odom_key, encode(Odom(x=0, y=0, yaw=0, v=0.5, w=0.1, stamp=1.1, seq=8)))
    assert svc.spin_pending() == 3
    assert not list(tmp_path.iterdir())  # written at close, not before
    svc.close()
    events = read_traces(tmp_path)["echo"]
    # both reached the process (the memory bus delivers on put) before the loop ran either
    assert [(k, topic, seq) for k, topic, seq, _ in events] == [
        ("recv", keys.ODOM, 7),
        ("recv", keys.ODOM, 8),
        *[
            (kind, topic, seq)
            for seq in (7, 8)
            for kind, topic in (("start", keys.ODOM), ("pub", keys.CMD_RAW), ("end", keys.ODOM))
        ],
    ]
    times = [t for *_, t in events]
    assert times == sorted(times)
    assert [p.name for p in tmp_path.iterdir()] == [f"echo-{os.getpid()}.json"]


def test_untraced_service_writes_nothing_and_a_bad_event_limit_is_named(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv(TRACE_ENV, raising=False)
    svc = Echo(EchoConfig(), MemoryBus())
    assert not svc.trace.on
    svc.close()
    monkeypatch.setenv(TRACE_ENV, str(tmp_path))
    monkeypatch.setenv(TRACE_EVENTS_ENV, "many")
    with pytest.raises(ValueError, match=TRACE_EVENTS_ENV):
        Echo(EchoConfig(), MemoryBus())
    monkeypatch.setenv(TRACE_EVENTS_ENV, "2")
    t = Trace.from_env("x")
    for seq in range(5):
        t.add("pub", "cmd/raw", seq)
    assert [e[2] for e in t.events] == [3, 4]  # the newest kept


def test_timeline_lines_up_the_services_events_by_tick() -> None:
    """Events of different services, as ms after their tick's origin; ticks without an origin
    or outside the chosen ones are left out; rows in the order of their medians."""
    traces = {
        "a": [("recv", "scan", 1, 10.001), ("recv", "scan", 2, 20.003)],
        "b": [("pub", "cmd", 1, 10.004), ("pub", "cmd", 2, 20.002), ("pub", "cmd", 3, 30.0)],
    }
    rows = timeline(traces, {1: 10.0, 2: 20.0})
    assert [(r["service"], r["kind"], r["n"]) for r in rows] == [("a", "recv", 2), ("b", "pub", 2)]
    assert np.isclose(rows[0]["median"], 2.0) and np.isclose(rows[1]["median"], 3.0)
    only2 = timeline(traces, {1: 10.0, 2: 20.0}, ticks={2})
    assert [(r["service"], round(r["median"], 6)) for r in only2] == [("b", 2.0), ("a", 3.0)]
    table = timeline_table(rows)
    assert any("| a | gets `scan` | 2.00 | - | - |" in line for line in table)
    assert any("| b | publishes `cmd` | 3.00 |" in line for line in table)
    assert timeline_table([]) == []


def test_origins_take_the_first_publication_and_refuse_ticks_starting_over() -> None:
    traces = {
        "sim": [("pub", "scan", 1, 10.0), ("pub", "scan", 2, 20.0)],
        "replay": [("pub", "scan", 1, 9.5), ("pub", "odom", 3, 30.0)],
    }
    assert origins(traces, "scan") == {1: 9.5, 2: 20.0}
    assert origins(traces, "cmd/safe") == {}
    resent = {"sim": [("pub", "scan", 0, 1.0), ("pub", "scan", 0, 1.2), ("pub", "scan", 1, 2.0)]}
    assert origins(resent, "scan") == {0: 1.0, 1: 2.0}  # a resent tick keeps its first time
    with pytest.raises(ValueError, match="sim published 'scan' with seq 0 after 1"):
        origins({"sim": [("pub", "scan", 1, 1.0), ("pub", "scan", 0, 5.0)]}, "scan")


def test_trace_command_prints_the_timeline_and_names_what_is_missing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from zenav.cli import main

    assert main(["trace", str(tmp_path)]) == 2
    assert "no trace files" in capsys.readouterr().err
    sim, perception = Trace(tmp_path, "sim"), Trace(tmp_path, "perception")
    for seq in range(3):
        t0 = 10.0 * seq
        sim.add("pub", "scan", seq, t0)
        perception.add("recv", "scan", seq, t0 + 0.001)
        perception.add("start", "scan", seq, t0 + 0.002)
        perception.add("pub", "perception/obstacles", seq, t0 + 0.003 + 0.001 * seq)
        perception.add("end", "scan", seq, t0 + 0.005)
    sim.write(), perception.write()
    assert main(["trace", str(tmp_path), "--skip", "1"]) == 0
    out = capsys.readouterr().out
    assert "2 ticks of perception, sim" in out
    assert "| perception | gets `scan` | 1.00 | 2.00 | 5.00 |" in out
    assert "| perception | publishes `perception/obstacles` | 4.50 |" in out  # ticks 1, 2: 4, 5
    assert main(["trace", str(tmp_path), "--origin", "odom"]) == 2
    assert "among: perception/obstacles, scan" in capsys.readouterr().err


def test_a_stop_signal_ends_the_loop_even_when_its_handler_outlasts_the_wait() -> None:
    """A signal that interrupts the loop's wait for an event, with a handler that returns after
    the wait's deadline, leaves CPython's ``SimpleQueue.get`` waiting with no timeout: the stop
    must wake the loop itself. A watchdog thread would release a hung loop (and say so)."""
    import signal
    import threading
    import time

    svc = Echo(EchoConfig(), MemoryBus())
    handled, done, rescued = threading.Event(), threading.Event(), threading.Event()

    def on_signal(signum: int, _frame: object) -> None:
        svc.stop()
        time.sleep(0.3)  # outlasts the loop's wait of 0.1 s
        handled.set()

    def watchdog() -> None:
        if not done.wait(30.0):
            rescued.set()
            svc._events.put((svc, 0, encode(Odom(x=0, y=0, yaw=0, v=0, w=0, stamp=0, seq=0))))

    main = threading.main_thread().ident
    assert main is not None and threading.get_ident() == main
    old = signal.signal(signal.SIGUSR2, on_signal)
    try:
        threading.Thread(target=watchdog, daemon=True).start()
        sender = threading.Timer(0.05, signal.pthread_kill, (main, signal.SIGUSR2))
        sender.start()
        svc.run()
        done.set()
        sender.join()
    finally:
        signal.signal(signal.SIGUSR2, old)
    assert handled.is_set()
    assert not rescued.is_set(), "the stopped loop waited on until the watchdog's event"


def test_a_stop_wakes_the_loop_without_taking_the_place_of_an_event() -> None:
    """The stop's wake-up is no event: events queued around it are still processed, and
    counted, by spin_pending."""
    bus = MemoryBus()
    svc = Echo(EchoConfig(), bus)
    odom_key = keys.key("tb3", keys.ODOM)
    bus.put(odom_key, encode(Odom(x=0, y=0, yaw=0, v=0.5, w=0.1, stamp=1.0, seq=1)))
    svc.stop()
    bus.put(odom_key, encode(Odom(x=0, y=0, yaw=0, v=0.5, w=0.1, stamp=1.1, seq=2)))
    assert svc.spin_pending() == 2 and svc.counters.received == 2
