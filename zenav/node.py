"""Service runtime: a thin shell that connects a pure core to the bus.

A service subclasses :class:`Service`, names its config dataclass, declares its ports from that
config, and implements one handler per input. The runtime:

- loads and validates the config from YAML and logs the effective values;
- opens the bus (Zenoh from ``config/zenoh/*.json5`` plus command-line overrides);
- subscribes its inputs; bus callbacks only enqueue, the service's own loop decodes and calls
  the handlers (one thread, no locks in service code); work the tick's critical path does not
  need waits with :meth:`Service.when_idle` until no event does;
- runs alone in its process (:func:`main`) or composed with others on one bus, one queue and
  one loop thread (:func:`serve`, started by ``zenav.launch.compose``);
- counts and drops payloads that do not decode (logged once per key and field), keeps running;
- declares the liveliness token ``zenav/{ns}/alive/{service}`` once set up;
- publishes :class:`~zenav.msg.ServiceStatus` periodically on ``zenav/{ns}/status/{service}``;
- stops cleanly on SIGINT / SIGTERM (closes the session, exit code 0; when stopping hangs,
  as Zenoh's session close sometimes does, it exits ``SHUTDOWN_GRACE_S`` after the signal
  anyway, its threads' stacks written to its log first; SIGUSR1 writes them at any time).

Minimal example (the shape of every service in ``services/``)::

    @dataclass(frozen=True)
    class EchoConfig:
        input: str = "scan"

    class Echo(Service[EchoConfig]):
        name = "echo"
        config_type = EchoConfig

        @classmethod
        def ports(cls, cfg):
            return [In(cfg.input, Scan, "on_scan")], [Out("echo", Scan)]

        def on_scan(self, scan: Scan) -> None:
            self.publish("echo", scan)
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import dataclasses
import faulthandler
import functools
import gc
import heapq
import json
import logging
import os
import queue
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Generic, TypeVar

from zenav import keys
from zenav.bus.base import Bus, Query
from zenav.config import project_path, to_dict
from zenav.errors import ConfigError, DecodeError, ZenavError
from zenav.msg import Message, ServiceStatus, decode, encode
from zenav.trace import Trace

C = TypeVar("C")

#: How often a service publishes its status [s] (wall clock: this is health, not control).
STATUS_PERIOD_S = 1.0

#: How long stopping (the loop's last handler, closing the services and the Zenoh session)
#: may take after a stop signal [s] before the process exits anyway (wall clock). Zenoh's
#: session close can hang on a callback thread (eclipse-zenoh/zenoh#969, zenoh-python#434).
#: Below a graph's ``stop_timeout_s`` (``launch/*.yaml``; checked), so that a hung service exits by
#: itself, with its stacks and its trace written, before it is killed.
SHUTDOWN_GRACE_S = 3.0

#: The port index of the event :meth:`Service.stop` queues to wake a waiting loop (no port).
WAKE = -1


@dataclass(frozen=True)
class In:
    """An input port: a topic (relative to the namespace), its message type and handler name.

    ``query=True`` declares a queryable instead: the handler returns the reply message.
    ``keep_last=True`` keeps only the newest unprocessed sample (sensor streams in real time).
    ``absolute=True`` means ``topic`` is a full key expression (e.g. the oracle's).
    ``decoder`` turns foreign payloads (e.g. ROS 2 CDR) into ``msg`` instead of the zenav
    codec; it raises :class:`~zenav.errors.DecodeError` on bad bytes.
    """

    topic: str
    msg: type[Message]
    handler: str
    query: bool = False
    keep_last: bool = False
    absolute: bool = False
    decoder: Callable[[bytes], Message] | None = None


@dataclass(frozen=True)
class Out:
    """An output port: a topic and its message type (``absolute`` as for :class:`In`).
    ``raw=True``: a foreign payload (e.g. ROS 2 CDR), sent with :meth:`Service.publish_raw`."""

    topic: str
    msg: type[Message]
    absolute: bool = False
    raw: bool = False


@dataclass
class Counters:
    """Health counters of a service since start."""

    received: int = 0
    published: int = 0
    dropped: int = 0
    errors: int = 0
    last_error: str = ""


class Service(Generic[C]):
    """Base of every zenav service. See the module docstring."""

    name: ClassVar[str] = ""
    config_type: ClassVar[type]
    #: Whether the service has its process to itself (:func:`serve` clears it for a composed
    #: process, after construction); a service may then use threads of its own.
    alone: bool = True

    def __init__(
        self,
        config: C,
        bus: Bus,
        ns: str = keys.DEFAULT_NS,
        instance: str | None = None,
        events: queue.SimpleQueue[tuple[Service[Any], int, Any]] | None = None,
    ) -> None:
        self.instance = instance or self.name
        self.cfg = config
        self.bus = bus
        self.ns = keys.check_ns(ns)
        self.log = logging.getLogger(f"zenav.{self.name}")
        self.counters = Counters()
        # shared by the services of one process (see run_services): one thread runs them all
        self._events: queue.SimpleQueue[tuple[Service[Any], int, Any]] = (
            events if events is not None else queue.SimpleQueue()
        )
        self._latest: dict[int, Any] = {}
        self._latest_lock = threading.Lock()
        self._stop = threading.Event()
        self._timers: list[tuple[float, int, float | None, Callable[[], None]]] = []
        self._idle: collections.deque[Callable[[], None]] = collections.deque()
        self._timer_id = 0
        self._seen_errors: set[tuple[str, str]] = set()
        self._t0 = time.monotonic()
        self._handles: list[Any] = []
        self.trace = Trace.from_env(self.instance)  # off unless $ZENAV_TRACE (zenav/trace.py)
        ins, outs = self.ports(config)
        self._inputs = list(ins)
        self._outputs = {o.topic: o for o in outs}
        self._out_keys = {o.topic: self._key(o.topic, o.absolute) for o in outs}
        self.setup()
        for i, port in enumerate(self._inputs):
            k = self._key(port.topic, port.absolute)
            if port.query:
                self._handles.append(bus.queryable(k, functools.partial(self._enqueue, i)))
            else:
                self._handles.append(bus.subscribe(k, functools.partial(self._on_sample, i)))
        self.every(STATUS_PERIOD_S, self.publish_status)
        self._token = bus.token(keys.alive(self.ns, self.instance))

    # -- to override -----------------------------------------------------------------------
    @classmethod
    def ports(cls, cfg: C) -> tuple[Sequence[In], Sequence[Out]]:
        """Inputs and outputs for this config. Pure: the launcher calls it to validate graphs."""
        return [], []

    def setup(self) -> None:
        """Build the core (called once before the inputs are subscribed)."""

    def teardown(self) -> None:
        """Release the core's resources (called once after the loop ends)."""

    # -- runtime ---------------------------------------------------------------------------
    def _key(self, topic: str, absolute: bool) -> str:
        return topic if absolute else keys.key(self.ns, topic)

    def _on_sample(self, index: int, _key: str, payload: bytes) -> None:
        # traced: the payload travels with the time it reached this process
        self._enqueue(index, (payload, time.perf_counter()) if self.trace.on else payload)

    def _enqueue(self, index: int, item: Any) -> None:
        # Runs on a bus thread: hand over and return, never block.
        if self._inputs[index].keep_last:
            with self._latest_lock:
                fresh = index not in self._latest
                self._latest[index] = item
            if fresh:
                self._events.put((self, index, None))
        else:
            self._events.put((self, index, item))

    def every(self, period: float, fn: Callable[[], None]) -> None:
        """Call ``fn`` every ``period`` seconds of wall time from the service loop."""
        self._timer_id += 1
        heapq.heappush(self._timers, (time.monotonic() + period, self._timer_id, period, fn))

    def after(self, delay: float, fn: Callable[[], None]) -> None:
        """Call ``fn`` once from the loop, ``delay`` seconds of wall time from now."""
        self._timer_id += 1
        heapq.heappush(self._timers, (time.monotonic() + delay, self._timer_id, None, fn))

    def when_idle(self, fn: Callable[[], None]) -> None:
        """Call ``fn`` from the loop once no event is waiting (work the tick's critical path
        does not need: in a composed process the other services' handlers go first)."""
        self._idle.append(fn)

    def _run_idle(self) -> bool:
        if not self._idle:
            return False
        fn = self._idle.popleft()
        try:
            fn()
        except Exception as e:
            self._handler_failed(f"idle:{getattr(fn, '__name__', 'fn')}", e)
        return True

    def publish(self, topic: str, msg: Message) -> None:
        """Publish ``msg`` on one of the declared output topics."""
        port = self._outputs.get(topic)
        if port is None:
            raise ZenavError(f"{self.name}: {topic!r} is not a declared output")
        if not isinstance(msg, port.msg):
            raise ZenavError(
                f"{self.name}: {topic} carries {port.msg.__name__}, not {type(msg).__name__}"
            )
        if self.trace.on:
            self.trace.add("pub", topic, int(getattr(msg, "seq", -1)))
        self.bus.put(self._out_keys[topic], encode(msg))
        self.counters.published += 1

    def publish_raw(self, topic: str, payload: bytes, attachment: bytes | None = None) -> None:
        """Publish foreign bytes on one of the declared ``raw`` output topics."""
        port = self._outputs.get(topic)
        if port is None or not port.raw:
            raise ZenavError(f"{self.name}: {topic!r} is not a declared raw output")
        self.bus.put(self._out_keys[topic], payload, attachment)
        self.counters.published += 1

    def note_error(self, where: str, kind: str, text: str) -> None:
        """Count an error; log it the first time this (where, kind) occurs."""
        self.counters.last_error = f"{where}: {text}"
        if (where, kind) not in self._seen_errors:
            self._seen_errors.add((where, kind))
            self.log.warning(
                "%s: %s (further ones of this kind are counted, not logged)", where, text
            )

    def _dispatch(self, index: int, item: Any) -> None:
        port = self._inputs[index]
        if item is None and port.keep_last:
            with self._latest_lock:
                item = self._latest.pop(index, None)
            if item is None:
                return
        self.counters.received += 1
        k = self._key(port.topic, port.absolute)
        handler = getattr(self, port.handler)
        if port.query:
            q: Query = item
            try:
                try:
                    msg = decode(q.payload, port.msg)
                except DecodeError as e:
                    self.counters.dropped += 1
                    self.note_error(k, e.field, str(e))
                    return
                reply = handler(msg)
                if reply is not None:
                    q.reply(q.key, encode(reply))
            except Exception as e:
                self._handler_failed(k, e)
            finally:
                q.finish()
            return
        t_recv = None
        if self.trace.on:
            item, t_recv = item
        try:
            msg = port.decoder(item) if port.decoder else decode(item, port.msg)
        except DecodeError as e:
            self.counters.dropped += 1
            self.note_error(k, e.field, str(e))
            return
        if t_recv is not None:
            seq = int(getattr(msg, "seq", -1))
            self.trace.add("recv", port.topic, seq, t_recv)
            self.trace.add("start", port.topic, seq)
        try:
            handler(msg)
        except Exception as e:
            self._handler_failed(k, e)
        if t_recv is not None:
            self.trace.add("end", port.topic, seq)

    def _handler_failed(self, key: str, e: Exception) -> None:
        self.counters.errors += 1
        self.note_error(key, type(e).__name__, f"handler failed: {type(e).__name__}: {e}")
        if (key, "trace:" + type(e).__name__) not in self._seen_errors:
            self._seen_errors.add((key, "trace:" + type(e).__name__))
            self.log.debug("%s", traceback.format_exc())

    def _run_timers(self) -> float:
        now = time.monotonic()
        while self._timers and self._timers[0][0] <= now:
            due, tid, period, fn = heapq.heappop(self._timers)
            try:
                fn()
            except Exception as e:
                self._handler_failed(f"timer:{getattr(fn, '__name__', 'fn')}", e)
            if period is not None:  # periodic (:meth:`every`); once (:meth:`after`) is done
                heapq.heappush(self._timers, (max(due + period, now), tid, period, fn))
        return self._timers[0][0] - time.monotonic() if self._timers else 0.1

    def spin_once(self, timeout: float = 0.0) -> bool:
        """Process at most one event (waiting up to ``timeout``) and due timers.

        Returns whether an event was processed. Tests over a MemoryBus drive a service with this.
        """
        return spin_once([self], self._events, timeout)

    def spin_pending(self) -> int:
        """Process every queued event; return how many."""
        n = 0
        while self.spin_once(0.0):
            n += 1
        return n

    def run(self) -> None:
        """The service loop: until :meth:`stop`."""
        self.log.info("%s running (ns=%s)", self.name, self.ns)
        while not self._stop.is_set():
            self.spin_once(0.1)

    def stop(self) -> None:
        """Ask the loop to end (safe from signal handlers and other threads), and wake it.

        The wake matters: a ``SimpleQueue.get(timeout)`` interrupted by a signal whose handler
        returns after the deadline waits on with a negative timeout, which in CPython's
        ``_queue`` means forever, until the next put (seen under load: a stopped service hung
        with no event coming, until its shutdown grace ran out). ``SimpleQueue.put`` is
        reentrant, documented safe in a signal handler."""
        self._stop.set()
        self._events.put((self, WAKE, None))

    @property
    def stopping(self) -> bool:
        return self._stop.is_set()

    def publish_status(self, state: str = "running") -> None:
        c = self.counters
        st = ServiceStatus(
            service=self.instance,
            state=state,
            received=c.received,
            published=c.published,
            dropped=c.dropped,
            last_error=c.last_error[:500],
            uptime=time.monotonic() - self._t0,
        )
        self.bus.put(keys.status(self.ns, self.instance), encode(st))

    def write_trace(self) -> None:
        """Write the trace once (no-op when tracing is off or it is written already): by
        :meth:`close`, or by the forced exit of a stop that hung before it."""
        if self.trace.written:
            return
        try:
            self.trace.write()
        except OSError as e:  # a trace is for diagnosis: losing it must not fail the stop
            self.log.warning("trace not written to %s: %s", self.trace.directory, e)

    def close(self) -> None:
        """Write the trace, undeclare the token and inputs, then tear the core down (the bus
        stays open). The trace comes first: a Zenoh call that hangs below cannot lose it."""
        self.write_trace()
        for h in [self._token, *self._handles]:
            h.undeclare()
        self._handles.clear()
        self.teardown()


def spin_once(
    services: Sequence[Service[Any]],
    events: queue.SimpleQueue[tuple[Service[Any], int, Any]],
    timeout: float,
) -> bool:
    """Run the due timers of ``services``, then at most one event of their shared queue, or,
    when none is waiting, one of their idle tasks (:meth:`Service.when_idle`); else wait for an
    event up to ``timeout`` (or less when a timer falls due first)."""
    wait = min([timeout, *(max(s._run_timers(), 0.0) for s in services)])
    try:
        svc, index, item = events.get_nowait()
    except queue.Empty:
        if any(s._run_idle() for s in services):
            return True
        try:
            svc, index, item = events.get(timeout=wait) if wait > 0 else events.get_nowait()
        except queue.Empty:
            return False
    if index == WAKE:  # a stop's wake-up (Service.stop), no event: the next one without waiting
        return spin_once(services, events, 0.0)
    svc._dispatch(index, item)
    return True


def run_services(
    services: Sequence[Service[Any]],
    events: queue.SimpleQueue[tuple[Service[Any], int, Any]],
) -> None:
    """The loop of a process that hosts several services on one queue and one thread (a
    composed process: their messages to one another are delivered within the process by the
    shared Zenoh session, and no handler ever runs beside another). Ends when any is stopped."""
    for s in services:
        s.log.info("%s running (ns=%s, composed with %d others)", s.name, s.ns, len(services) - 1)
    while not any(s.stopping for s in services):
        spin_once(services, events, 0.1)


def check_defer(mode: str, defer_s: float) -> None:
    """Validate a service's ``mode`` and ``realtime_defer_s``: a lidar period (0.1 s) or more
    would put each tick's work off past the next tick's."""
    if mode not in ("lockstep", "realtime"):
        raise ValueError(f"mode must be lockstep or realtime, not {mode!r}")
    if not 0.0 <= defer_s < 0.1:
        raise ValueError(
            f"realtime_defer_s must be in [0, 0.1) s (under a lidar period), not {defer_s}"
        )


class SeqJoin:
    """Joins the latest message of several topics by lockstep tick (``seq``).

    ``add(topic, msg)`` stores a message; when every topic has one with the same seq, returns
    them as a dict (and forgets that seq and older ones). Ticks that never complete are
    dropped once ``window`` newer ones have started (counted in ``dropped``).
    """

    def __init__(self, topics: Sequence[str], window: int = 8) -> None:
        self.topics = list(topics)
        self.window = window
        self._pending: dict[int, dict[str, Any]] = {}
        self._last = -1
        self.dropped = 0

    def add(self, topic: str, msg: Any) -> dict[str, Any] | None:
        k = int(msg.seq)
        if k < self._last - self.window:  # the sequence restarted (a new episode)
            self.dropped += len(self._pending)
            self._pending.clear()
            self._last = -1
        slot = self._pending.setdefault(k, {})
        slot[topic] = msg
        if len(slot) == len(self.topics):
            self._last = max(self._last, k)
            for old in [s for s in self._pending if s <= k]:
                if old != k:
                    self.dropped += 1
                del self._pending[old]
            return slot
        stale = [s for s in self._pending if s < k - self.window]
        for s in stale:
            del self._pending[s]
            self.dropped += 1
        return None

    def reset(self) -> None:
        self._pending.clear()
        self._last = -1


def _parser(cls: type[Service[Any]]) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=f"python -m services.{cls.name}",
        description=(cls.__doc__ or cls.name).strip().splitlines()[0],
    )
    p.add_argument(
        "--config",
        default=f"config/services/{cls.name}.yaml",
        help="service config YAML (default: %(default)s)",
    )
    p.add_argument(
        "--zenoh",
        default="config/zenoh/local.json5",
        help="Zenoh config json5 (default: %(default)s)",
    )
    p.add_argument("--connect", action="append", help="Zenoh endpoint to connect to (repeatable)")
    p.add_argument("--listen", action="append", help="Zenoh endpoint to listen on (repeatable)")
    p.add_argument(
        "--ns",
        default=os.environ.get("ZENAV_NS", keys.DEFAULT_NS),
        help="robot namespace (default: $ZENAV_NS or %(default)s)",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="FIELD=YAML",
        help="override one config field, e.g. --set lockstep=false (repeatable)",
    )
    p.add_argument("--name", default=cls.name, help="instance name for liveliness and status")
    p.add_argument(
        "--watch-parent",
        type=int,
        default=0,
        metavar="PID",
        help="exit when process PID is gone (the launcher passes its own pid)",
    )
    p.add_argument("--log-level", default="INFO", help="logging level (default: %(default)s)")
    return p


def load_service_config(cls: type[Service[Any]], path: str | Path, sets: Sequence[str] = ()) -> Any:
    """Load a service's config file and apply ``FIELD=YAML`` overrides (validated the same way)."""
    import yaml

    from zenav.config import from_dict, read_config

    raw = read_config(path)
    if not sets:
        return from_dict(cls.config_type, raw, str(path))
    data = raw or {}
    if not isinstance(data, dict):
        raise ConfigError(str(path), "", "must be a mapping")
    for s in sets:
        if "=" not in s:
            raise ConfigError("--set", s, "expected FIELD=VALUE")
        k, v = s.split("=", 1)
        node = data
        parts = k.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = yaml.safe_load(v)
    return from_dict(cls.config_type, data, f"{path} (with --set)")


def setup_logging(level: str) -> None:
    logging.basicConfig(
        level=getattr(logging, level.upper(), logging.INFO),
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
        stream=sys.stderr,
    )


def main(cls: type[Service[Any]], argv: Sequence[str] | None = None) -> int:
    """Entry point of a service process: parse args, load config, open Zenoh, run, close."""
    args = _parser(cls).parse_args(argv)
    return serve([(cls, args)], args)


def serve(specs: Sequence[tuple[type[Service[Any]], argparse.Namespace]], proc: Any) -> int:
    """Run one or more services in this process: load and check every config first, open one
    Zenoh session (``proc``: zenoh, connect, listen, ns, watch_parent, log_level), build the
    services on one shared queue, run them on one thread until a signal, close.

    Exit codes: 0 stopped (also when closing the bus hangs: after ``SHUTDOWN_GRACE_S`` the
    process exits anyway, with a warning), 2 a config refused, 3 a service could not start."""
    from zenav.bus.zenoh_bus import ZenohBus, zenoh_config

    setup_logging(proc.log_level)
    logs = [logging.getLogger(f"zenav.{cls.name}") for cls, _ in specs]
    cfgs = []
    for (cls, args), log in zip(specs, logs, strict=True):
        try:
            cfgs.append(load_service_config(cls, project_path(args.config), args.set))
        except ConfigError as e:
            log.error("refused config: %s", e)
            return 2
        log.info("effective config: %s", json.dumps(to_dict(cfgs[-1]), sort_keys=True))
    try:
        zconf = zenoh_config(proc.zenoh, connect=proc.connect, listen=proc.listen)
    except ConfigError as e:
        logs[0].error("refused config: %s", e)
        return 2
    stop = threading.Event()
    svcs: list[Service[Any]] = []
    names = [cls.name for cls, _ in specs]
    guard: threading.Timer | None = None  # armed by a stop signal, or once the services close

    def on_signal(signum: int, _frame: object) -> None:
        nonlocal guard
        stop.set()
        for s in svcs:
            s.stop()
        if guard is None:  # the grace counts from the signal: the launcher's kill does too
            guard = _shutdown_guard(logs, names, SHUTDOWN_GRACE_S, svcs=svcs)

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    # `kill -USR1 <pid>` writes every thread's stack to the log, even while a C call holds
    # the interpreter (a service that seems stuck can be asked where)
    faulthandler.register(signal.SIGUSR1, file=sys.stderr, all_threads=True)
    events: queue.SimpleQueue[tuple[Service[Any], int, Any]] = queue.SimpleQueue()
    try:
        with ZenohBus(zconf, local=len(specs) > 1) as bus:
            try:
                for (cls, args), cfg in zip(specs, cfgs, strict=True):
                    svcs.append(cls(cfg, bus, proc.ns, args.name, events))
                    svcs[-1].alone = len(specs) == 1
            except ZenavError as e:
                logs[len(svcs)].error("cannot start: %s", e)
                if guard is not None:
                    guard.cancel()
                guard = _shutdown_guard(logs, names, SHUTDOWN_GRACE_S, code=3)
                for s in svcs:
                    s.close()
                return 3
            if stop.is_set():
                svcs[0].stop()
            if proc.watch_parent:
                parent = proc.watch_parent

                def check_parent() -> None:
                    if os.getppid() != parent:
                        logs[0].warning("launcher (pid %d) is gone: stopping", parent)
                        svcs[0].stop()

                svcs[0].every(0.5, check_parent)
            # everything built so far (modules, models, configs) lives as long as the process:
            # out of the collector's sight, so a full collection on a tick scans only what
            # the ticks themselves left behind, not a torch import's million objects
            gc.collect()
            gc.freeze()
            try:
                if len(svcs) == 1:
                    svcs[0].run()
                else:
                    run_services(svcs, events)
            finally:
                if guard is None:  # stopped without a signal (the launcher gone)
                    guard = _shutdown_guard(logs, names, SHUTDOWN_GRACE_S, svcs=svcs)
                for s in svcs:
                    with contextlib.suppress(Exception):
                        s.publish_status("stopping")
                    s.close()
    finally:
        if guard is not None:
            guard.cancel()
    for log, (cls, _) in zip(logs, specs, strict=True):
        log.info("%s stopped", cls.name)
    return 0


def _shutdown_guard(
    logs: Sequence[logging.Logger],
    names: Sequence[str],
    grace: float,
    code: int = 0,
    svcs: Sequence[Service[Any]] = (),
) -> threading.Timer:
    """A timer that ends the process with exit code ``code`` if stopping (the loop, closing
    the services and the bus) has not finished within ``grace`` seconds (a library hang must
    not keep a stopped service alive until it is killed); cancel it once closed. Before it
    exits it writes the traces of ``svcs`` (a hung loop never reaches :meth:`Service.close`)
    and every thread's stack to the log: where the stop hung."""

    def force_exit() -> None:
        for log in logs:
            log.warning("stopping did not finish within %.1f s: exiting anyway", grace)
        for s in svcs:  # the events are copied under the interpreter lock: a hung loop adds none
            s.write_trace()
        sys.stderr.write("stacks of the threads at the forced exit:\n")
        faulthandler.dump_traceback(file=sys.stderr, all_threads=True)
        for log, name in zip(logs, names, strict=True):
            log.info("%s stopped", name)
        logging.shutdown()
        sys.stderr.flush()
        os._exit(code)

    t = threading.Timer(grace, force_exit)
    t.daemon = True
    t.start()
    return t


def service_fields(cls: type[Service[Any]]) -> list[str]:
    """Names of a service config's fields (for docs and --help)."""
    return [f.name for f in dataclasses.fields(cls.config_type)]
