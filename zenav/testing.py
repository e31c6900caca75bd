"""Test harness: isolated Zenoh endpoints, services started as real processes, peer sessions.

Used by ``tests/conftest.py``; usable by anyone writing a service test::

    def test_sim(zbus, start_service):
        svc = start_service("sim", sets=["backend=fast"])
        ...  # zbus plays the service's peers
"""

from __future__ import annotations

import os
import queue
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Generic, TypeVar

from zenav import keys
from zenav.bus.zenoh_bus import ZenohBus, zenoh_config
from zenav.config import ROOT
from zenav.errors import ServiceError
from zenav.launch.runner import free_port
from zenav.msg import Message, decode, encode

M = TypeVar("M", bound=Message)

#: Generous readiness timeout [s]: a cold start compiles numba kernels.
READY_TIMEOUT_S = 90.0


def client_config_as(identity: str, folder: Path) -> str:
    """A Zenoh client config like a robot node's (config/zenoh/robot_node.json5) presenting
    ``identity``'s certificate instead: for tests that knock on a robot's router as someone."""
    f = folder / f"{identity}.json5"
    f.write_text(
        (ROOT / "config/zenoh/robot_node.json5").read_text().replace("robot.", f"{identity}.")
    )
    return str(f)


def isolated_endpoint() -> str:
    """A fresh loopback endpoint (multicast scouting is off in every zenav config)."""
    return f"tcp/127.0.0.1:{free_port()}"


def open_test_bus(listen: str) -> ZenohBus:
    """A peer session listening on ``listen``: the meeting point of a test."""
    return ZenohBus(zenoh_config(listen=[listen], connect=[]))


class ServiceProcess:
    """A service started as ``python -m services.<name>``, connected to a test endpoint."""

    def __init__(
        self,
        name: str,
        endpoint: str,
        ns: str = keys.DEFAULT_NS,
        config: str | None = None,
        sets: Sequence[str] = (),
        instance: str | None = None,
    ) -> None:
        self.name = name
        self.instance = instance or name
        self.ns = ns
        self.log = Path(tempfile.mkstemp(prefix=f"zenav-{self.instance}-", suffix=".log")[1])
        cmd = [
            sys.executable,
            "-u",
            "-m",
            f"services.{name}",
            "--connect",
            endpoint,
            "--ns",
            ns,
            "--name",
            self.instance,
        ]
        if config:
            cmd += ["--config", config]
        for s in sets:
            cmd += ["--set", s]
        env = {**os.environ, "OMP_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1"}
        self._logf = self.log.open("w")
        self.proc = subprocess.Popen(
            cmd,
            cwd=ROOT,
            stdout=self._logf,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            env=env,
            start_new_session=True,
        )

    def output(self) -> str:
        if not self._logf.closed:
            self._logf.flush()
        return self.log.read_text(errors="replace")

    def wait_ready(self, bus: ZenohBus, timeout: float = READY_TIMEOUT_S) -> None:
        """Wait for the liveliness token; raise with the log tail if it does not come."""
        deadline = time.monotonic() + timeout
        key = keys.alive(self.ns, self.instance)
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise ServiceError(
                    f"{self.instance} exited with {self.proc.returncode}:\n{self.output()[-3000:]}"
                )
            if key in bus.alive(key, timeout=0.5):
                return
            time.sleep(0.1)
        raise ServiceError(
            f"{self.instance} did not come up in {timeout} s:\n{self.output()[-3000:]}"
        )

    def stop(self, sig: int = signal.SIGTERM, timeout: float = 10.0) -> int:
        """Signal the process and wait for it; returns its exit code (kills on timeout)."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(5)
        self._logf.close()
        return int(self.proc.returncode)


class Inbox(Generic[M]):
    """Collects decoded messages of one type from a key (undecodable ones are counted)."""

    def __init__(self, bus: ZenohBus, key: str, msg: type[M]) -> None:
        self.msg = msg
        self.q: queue.Queue[M] = queue.Queue()
        self.bad = 0
        self._h = bus.subscribe(key, self._on)

    def _on(self, _k: str, payload: bytes) -> None:
        try:
            self.q.put(decode(payload, self.msg))
        except Exception:
            self.bad += 1

    def get(self, timeout: float = 10.0) -> M:
        try:
            return self.q.get(timeout=timeout)
        except queue.Empty:
            raise TimeoutError(f"no {self.msg.TAG} within {timeout} s") from None

    def wait_for(self, pred: Callable[[M], bool], timeout: float = 10.0) -> M:
        """The first message satisfying ``pred`` (others are discarded)."""
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError(f"no matching {self.msg.TAG} within {timeout} s")
            m = self.get(left)
            if pred(m):
                return m

    def drain(self) -> list[M]:
        out: list[M] = []
        while True:
            try:
                out.append(self.q.get_nowait())
            except queue.Empty:
                return out

    def close(self) -> None:
        self._h.undeclare()


def query_one(
    bus: ZenohBus, key: str, req: Message, reply_type: type[M], timeout: float = 10.0
) -> M:
    """Send one query and decode its single reply."""
    replies = bus.query(key, encode(req), timeout)
    if not replies:
        raise TimeoutError(f"no reply from {key} within {timeout} s")
    return decode(replies[0][1], reply_type)
