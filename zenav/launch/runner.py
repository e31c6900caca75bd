"""Start a graph's services as subprocesses, watch them, restart them, stop them all.

Each child runs ``python -m services.<service>`` (or, for the nodes that share a ``process``,
``python -m zenav.launch.compose`` hosting them all) in its own process group (so a stop signal
reaches everything it started), connects to the launcher's Zenoh endpoint, and exits by itself
if the launcher vanishes (``--watch-parent``). The launcher never forks after opening Zenoh:
children are started with ``subprocess`` (fork + exec).
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, TextIO

from zenav import keys
from zenav.bus.zenoh_bus import ZenohBus, zenoh_config
from zenav.config import ROOT, project_path
from zenav.errors import ServiceError
from zenav.launch.graph import Graph, Node, processes
from zenav.msg import ServiceStatus, decode
from zenav.trace import TRACE_ENV

#: Lines of a child's log kept in memory for error messages.
LOG_TAIL_LINES = 30


def free_port() -> int:
    """A free TCP port on loopback (for tests and graphs with port 0)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def resolve_endpoint(ep: str) -> str:
    """Replace port 0 in a tcp or tls endpoint with a free port (the launcher listens on it)."""
    proto, _, rest = ep.partition("/")
    host, _, port = rest.rpartition(":")
    if proto in ("tcp", "tls") and port == "0":
        return f"{proto}/{host}:{free_port()}"
    return ep


#: Environment variable naming the other half's endpoints (comma-separated).
CONNECT_ENV = "ZENAV_CONNECT"


def connect_endpoints(graph: Graph, given: list[str] | None) -> list[str]:
    """Where the launcher connects: ``given`` (command line), else ``$ZENAV_CONNECT``, else the
    graph's ``connect``."""
    if given:
        return list(given)
    env = os.environ.get(CONNECT_ENV, "").strip()
    if env:
        return [e.strip() for e in env.split(",") if e.strip()]
    return list(graph.connect)


@dataclass
class Child:
    """Runtime state of one OS process: one node's, or the composed nodes of a ``process``."""

    name: str
    nodes: list[Node]
    proc: subprocess.Popen[str] | None = None
    restarts: int = 0
    state: str = "pending"  # pending, starting, up, exited, failed, backoff, stopped
    up: dict[str, bool] = field(default_factory=dict)  # node id -> liveliness token seen
    next_start: float = 0.0
    exit_code: int | None = None
    tail: deque[str] = field(default_factory=lambda: deque(maxlen=LOG_TAIL_LINES))
    status: dict[str, ServiceStatus] = field(default_factory=dict)  # node id -> last status
    reader: threading.Thread | None = None

    @property
    def node(self) -> Node:
        """The first node (its machine, zenoh, restart and env hold for all of them)."""
        return self.nodes[0]

    @property
    def alive(self) -> bool:
        return all(self.up.get(n.id, False) for n in self.nodes)


class Launcher:
    """Runs (part of) a graph. Use as a context manager: ``with Launcher(g) as L: L.wait_ready()``.

    Args:
        graph: a validated graph.
        nodes: the nodes to start (default all).
        log_dir: per-service log files go here (``<id>.log``).
        console: where prefixed child output goes (None = nowhere).
        extra_args: more command-line arguments per node id (e.g. ``--set`` overrides).
        listen: replaces the graph's ``listen`` (where the other half connects).
        connect: extra Zenoh endpoints the launcher connects to, e.g. the other half of a split
            graph (default: ``$ZENAV_CONNECT`` or the graph's ``connect``). Without a
            ``router`` in the graph every node connects there too.
    """

    def __init__(
        self,
        graph: Graph,
        nodes: list[Node] | None = None,
        log_dir: str | Path | None = None,
        console: TextIO | None = sys.stdout,
        connect: list[str] | None = None,
        endpoint: str | None = None,
        extra_args: dict[str, list[str]] | None = None,
        listen: list[str] | None = None,
    ) -> None:
        self.graph = graph
        self.nodes = list(nodes if nodes is not None else graph.nodes)
        self.log_dir = Path(log_dir or ROOT / "runs" / "logs" / graph.name)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.console = console
        self.endpoint = resolve_endpoint(endpoint or graph.endpoint)
        self.connect = connect_endpoints(graph, connect)
        self.listen = list(listen if listen is not None else graph.listen)
        self.extra_args = dict(extra_args or {})
        self.children = {u: Child(u, ns) for u, ns in processes(self.nodes).items()}
        self._unit = {n.id: n.unit for n in self.nodes}
        self._lock = threading.Lock()
        self._console_lock = threading.Lock()
        self.bus: ZenohBus | None = None
        self._closed = False

    # -- lifecycle -------------------------------------------------------------------------
    def __enter__(self) -> Launcher:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def start(self) -> None:
        """Open the launcher's Zenoh session (the graph's meeting point) and start every child."""
        g = self.graph
        conf = zenoh_config(
            g.router or g.zenoh,
            listen=[self.endpoint, *self.listen],
            connect=self.connect or None,  # none given: the config file's own (if any)
        )
        self.bus = ZenohBus(conf)
        self.bus.watch_alive(keys.alive_all(self.graph.namespace), self._on_alive)
        self.bus.subscribe(keys.status_all(self.graph.namespace), self._on_status)
        for c in self.children.values():
            self._spawn(c)

    def _on_alive(self, key: str, is_alive: bool) -> None:
        name = keys.service_of_alive(key)
        with self._lock:
            c = self.children.get(self._unit.get(name, ""))
            if c is not None:
                c.up[name] = is_alive
                if c.alive and c.state == "starting":
                    c.state = "up"

    def _on_status(self, key: str, payload: bytes) -> None:
        name = keys.service_of_alive(key)
        try:
            st = decode(payload, ServiceStatus)
        except Exception:
            return
        with self._lock:
            c = self.children.get(self._unit.get(name, ""))
            if c is not None:
                c.status[name] = st

    def _service_args(self, n: Node) -> list[str]:
        """A node's own arguments: its config, overrides and extra arguments."""
        cmd = ["--config", str(project_path(n.config))] if n.config else []
        return cmd + list(n.args) + list(self.extra_args.get(n.id, []))

    def _command(self, c: Child) -> list[str]:
        n = c.node
        cmd = [sys.executable, "-u", "-m"]
        if len(c.nodes) == 1 and not n.process:
            cmd += [f"services.{n.service}", "--name", n.id, *self._service_args(n)]
        else:
            cmd += ["zenav.launch.compose"]
            for m in c.nodes:
                spec = {"id": m.id, "service": m.service, "argv": self._service_args(m)}
                cmd += ["--node", json.dumps(spec)]
        cmd += ["--zenoh", str(project_path(n.zenoh or self.graph.zenoh))]
        # behind a router, nodes reach the other half through it, never directly
        for ep in [self.endpoint] if self.graph.router else [self.endpoint, *self.connect]:
            cmd += ["--connect", ep]
        return [*cmd, "--ns", self.graph.namespace, "--watch-parent", str(os.getpid())]

    def _spawn(self, c: Child) -> None:
        n = c.node
        env = {**os.environ, **n.env}
        if env.get(TRACE_ENV):  # the children run in the project root, not in the caller's cwd
            env[TRACE_ENV] = str(Path(env[TRACE_ENV]).resolve())
        env.setdefault("PYTHONUNBUFFERED", "1")
        # Keep numeric libraries to one thread per service on small machines, unless told.
        env.setdefault("OMP_NUM_THREADS", "1")
        env.setdefault("MKL_NUM_THREADS", "1")
        env.setdefault("NUMBA_NUM_THREADS", "1")
        env.setdefault("OPENBLAS_NUM_THREADS", "1")
        log_path = self.log_dir / f"{c.name}.log"
        logf = log_path.open("a")
        logf.write(f"--- start {time.strftime('%Y-%m-%d %H:%M:%S')} (restart {c.restarts})\n")
        logf.flush()
        c.proc = subprocess.Popen(
            self._command(c),
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            text=True,
            bufsize=1,
            cwd=str(ROOT),
            env=env,
            start_new_session=True,
        )
        c.state = "starting"
        c.exit_code = None
        c.reader = threading.Thread(
            target=self._pump, args=(c, c.proc.stdout, logf), name=f"log-{c.name}", daemon=True
        )
        c.reader.start()

    def _pump(self, c: Child, stream: IO[str] | None, logf: IO[str]) -> None:
        assert stream is not None
        try:
            for line in stream:
                logf.write(line)
                logf.flush()
                c.tail.append(line.rstrip("\n"))
                if self.console is not None:
                    with self._console_lock:
                        self.console.write(f"[{c.name}] {line}")
                        self.console.flush()
        finally:
            logf.close()
            stream.close()

    def pids(self) -> dict[str, int]:
        """Current pid of each running child, by process name (a node's id unless composed)."""
        return {i: c.proc.pid for i, c in self.children.items() if c.proc and c.proc.poll() is None}

    def wait_ready(
        self, timeout: float | None = None, cancel: threading.Event | None = None
    ) -> None:
        """Block until every child's liveliness token is up (or ``cancel`` is set).

        Raises:
            ServiceError: naming the services that did not come up, with the tail of their logs.
        """
        deadline = time.monotonic() + (
            timeout if timeout is not None else self.graph.ready_timeout_s
        )
        while time.monotonic() < deadline:
            if cancel is not None and cancel.is_set():
                raise ServiceError("interrupted while waiting for the services to come up")
            self.poll()
            with self._lock:
                if all(c.alive for c in self.children.values()):
                    return
                dead = [c for c in self.children.values() if c.state == "failed"]
            if dead:
                break
            time.sleep(0.05)
        with self._lock:
            missing = [c for c in self.children.values() if not c.alive]
            down = [n.id for c in missing for n in c.nodes if not c.up.get(n.id, False)]
        parts = []
        for c in missing:
            tail = "\n    ".join(list(c.tail)[-10:]) or "(no output)"
            parts.append(f"{c.name} ({c.state}, exit {c.exit_code}):\n    {tail}")
        raise ServiceError("services did not come up: " + "; ".join(down) + "\n" + "\n".join(parts))

    def poll(self) -> None:
        """Reap exited children and restart them per their policy (call regularly)."""
        now = time.monotonic()
        for c in self.children.values():
            if c.state in ("stopped", "failed", "exited"):
                continue
            if c.state == "backoff":
                if now >= c.next_start:
                    c.restarts += 1
                    self._spawn(c)
                continue
            assert c.proc is not None
            rc = c.proc.poll()
            if rc is None:
                continue
            c.exit_code = rc
            with self._lock:
                c.up.clear()
            pol = c.node.restart
            again = pol.policy == "always" or (pol.policy == "on-failure" and rc != 0)
            if again and c.restarts < pol.max_restarts:
                delay = min(pol.backoff_s * (2**c.restarts), pol.backoff_max_s)
                c.state = "backoff"
                c.next_start = now + delay
                self._say(f"{c.name} exited with {rc}; restarting in {delay:.1f} s")
            else:
                c.state = "failed" if rc != 0 else "exited"
                self._say(f"{c.name} exited with {rc}; not restarting ({c.state})")

    def _say(self, text: str) -> None:
        if self.console is not None:
            with self._console_lock:
                self.console.write(f"[launch] {text}\n")
                self.console.flush()

    def table(self) -> str:
        """The status table: one row per node."""
        rows = [
            (
                "node",
                "service",
                "machine",
                "pid",
                "state",
                "alive",
                "restarts",
                "recv",
                "pub",
                "drop",
                "last error",
            )
        ]
        with self._lock:
            for c in self.children.values():
                pid = str(c.proc.pid) if c.proc and c.proc.poll() is None else "-"
                for n in c.nodes:
                    st = c.status.get(n.id)
                    rows.append(
                        (
                            n.id,
                            n.service,
                            n.machine,
                            pid,
                            c.state,
                            "yes" if c.up.get(n.id, False) else "no",
                            str(c.restarts),
                            str(st.received) if st else "-",
                            str(st.published) if st else "-",
                            str(st.dropped) if st else "-",
                            (st.last_error[:40] if st else ""),
                        )
                    )
        widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
        return "\n".join(
            "  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True)).rstrip() for r in rows
        )

    def all_done(self) -> bool:
        return all(c.state in ("failed", "exited", "stopped") for c in self.children.values())

    def stop(self) -> None:
        """SIGTERM every child's process group, wait, SIGKILL stragglers, close the session."""
        if self._closed:
            return
        self._closed = True
        procs = [c.proc for c in self.children.values() if c.proc is not None]
        for p in procs:
            _signal_group(p, signal.SIGTERM)
        deadline = time.monotonic() + self.graph.stop_timeout_s
        for p in procs:
            with contextlib.suppress(subprocess.TimeoutExpired):
                p.wait(timeout=max(0.05, deadline - time.monotonic()))
        for p in procs:
            # Kill the whole group even if the leader exited: it may have left children.
            _signal_group(p, signal.SIGKILL)
            with contextlib.suppress(subprocess.TimeoutExpired):
                p.wait(timeout=2.0)
        for c in self.children.values():
            c.state = "stopped"
            if c.reader is not None:
                c.reader.join(timeout=2.0)
        if self.bus is not None:
            self.bus.close()
            self.bus = None


def _signal_group(p: subprocess.Popen[str], sig: int) -> None:
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(p.pid, sig)


def run_foreground(
    launcher: Launcher, status_every_s: float = 5.0, out: TextIO = sys.stdout
) -> int:
    """``zenav launch``: start, wait for readiness, show status, restart, stop on a signal."""
    stop = threading.Event()

    def on_signal(signum: int, _f: object) -> None:
        stop.set()

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    rc = 0
    try:
        launcher.start()
        try:
            launcher.wait_ready(cancel=stop)
        except ServiceError as e:
            out.write(f"[launch] {e}\n")
            return 0 if stop.is_set() else 1
        out.write(f"[launch] all services up (endpoint {launcher.endpoint})\n{launcher.table()}\n")
        out.flush()
        last_table = time.monotonic()
        last_states = None
        while not stop.is_set():
            launcher.poll()
            states = tuple((c.state, c.alive, c.restarts) for c in launcher.children.values())
            now = time.monotonic()
            if states != last_states or now - last_table >= status_every_s:
                if last_states is not None:
                    out.write(launcher.table() + "\n")
                    out.flush()
                last_states = states
                last_table = now
            if launcher.all_done():
                rc = 0 if all(c.state == "exited" for c in launcher.children.values()) else 1
                break
            stop.wait(0.1)
    finally:
        launcher.stop()
        for s, h in old.items():
            signal.signal(s, h)
        out.write("[launch] stopped\n")
        out.flush()
    return rc
