"""Services and the launcher as real processes over Zenoh on loopback."""

from __future__ import annotations

import itertools
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from zenav import keys
from zenav.bus.zenoh_bus import ZenohBus
from zenav.msg import EpisodeReply, EpisodeRequest, Odom, ServiceStatus
from zenav.testing import Inbox, query_one
from zenav.worlds.scenario import load_scenario

NS = "tb3"


def test_service_process_comes_up_answers_and_survives_garbage(
    zbus: ZenohBus, start_service
) -> None:  # type: ignore[no-untyped-def]
    odom = Inbox(zbus, keys.key(NS, keys.ODOM), Odom)
    status = Inbox(zbus, keys.status(NS, "sim"), ServiceStatus)
    sim = start_service("sim", sets=["backend=fast", "autostart=false", "lockstep_timeout_s=60"])
    rep = query_one(
        zbus,
        keys.key(NS, keys.SIM_EPISODE),
        EpisodeRequest(op="reset", scenario="home1", task=0, seed=3),
        EpisodeReply,
    )
    expected = tuple(load_scenario("home1").tasks[0].start[:2])  # type: ignore[index]
    assert rep.ok and rep.episode == 1 and tuple(rep.start[:2]) == expected
    first = odom.wait_for(lambda o: o.seq == 0)
    assert (first.x, first.y) == expected
    # garbage on its command input: counted, dropped, the service keeps running and answering
    for payload in (b"\xff\x00junk", b"", b"\x93\x01\x02"):
        zbus.put(keys.key(NS, keys.CMD_SAFE), payload)
    st = status.wait_for(lambda s: s.dropped >= 3, timeout=15)
    assert "cmd/safe" in st.last_error
    rep2 = query_one(zbus, keys.key(NS, keys.SIM_EPISODE), EpisodeRequest(op="info"), EpisodeReply)
    assert rep2.ok and rep2.episode == 1
    # a bad query payload gets no reply but does not kill the service
    assert zbus.query(keys.key(NS, keys.SIM_EPISODE), b"nonsense", 1.0) == []
    assert sim.proc.poll() is None
    assert sim.stop(signal.SIGINT) == 0
    assert "stopped" in sim.output()


#: A service process whose stop hangs, with a short shutdown grace: its Zenoh session close
#: (as Zenoh's sometimes does on a callback thread), or its loop (a handler that never returns).
_HANGING = """
import sys, time
import zenav.bus.zenoh_bus as zb
import zenav.node as node
if sys.argv[1] == "close":
    zb.ZenohBus.close = lambda self: time.sleep(3600)
else:
    node.Service.run = lambda self: time.sleep(3600)
node.SHUTDOWN_GRACE_S = 1.0
from services.perception import PerceptionService
sys.exit(node.main(PerceptionService, sys.argv[2:]))
"""


@pytest.mark.parametrize("where", ["close", "loop"])
def test_service_exits_when_its_stop_hangs(
    where: str, endpoint: str, zbus: ZenohBus, tmp_path: Path
) -> None:
    """A stopped service whose bus close, or whose loop, hangs still exits (code 0) within the
    grace after the signal, says why, writes where each thread was and its trace (a hung loop
    never reaches the service's close); it is never left running until killed."""
    from zenav.config import ROOT
    from zenav.trace import TRACE_ENV, read_traces

    proc = subprocess.Popen(
        [sys.executable, "-u", "-c", _HANGING, where, "--connect", endpoint, "--ns", NS],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        cwd=ROOT,
        env={**os.environ, TRACE_ENV: str(tmp_path / "trace")},
    )
    try:
        deadline = time.monotonic() + 60
        key = keys.alive(NS, "perception")
        while key not in zbus.alive(key, timeout=0.5):
            assert proc.poll() is None and time.monotonic() < deadline, "perception did not start"
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0
    assert "did not finish within 1.0 s" in out and "perception stopped" in out
    assert "stacks of the threads at the forced exit" in out
    assert "<lambda>" in out  # the hung frame: the patched close or loop
    assert set(read_traces(tmp_path / "trace")) == {"perception"}, out


def test_service_refuses_bad_config(tmp_path: Path, endpoint: str) -> None:
    bad = tmp_path / "sim.yaml"
    bad.write_text("backend: fast\nmode: sometimes\n")
    r = subprocess.run(
        [sys.executable, "-m", "services.sim", "--config", str(bad), "--connect", endpoint],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2
    assert str(bad) in r.stderr and "mode" in r.stderr


def _children_of(launcher_pid: int) -> dict[int, str]:
    """Service processes started by a launcher: they carry --watch-parent <pid>."""
    out = {}
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            args = (d / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if (
            b"--watch-parent" in args
            and args[args.index(b"--watch-parent") + 1] == str(launcher_pid).encode()
            and b"--name" in args
        ):
            name = args[args.index(b"--name") + 1].decode()
            out[int(d.name)] = name
    return out


def _wait(pred, timeout: float, what: str):  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        v = pred()
        if v:
            return v
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for {what}")


def test_launcher_starts_restarts_and_leaves_no_child(
    tmp_path: Path, zbus: ZenohBus, endpoint: str
) -> None:
    cfg = tmp_path / "sim.yaml"
    cfg.write_text("backend: fast\nautostart: false\n")
    graph = tmp_path / "g.yaml"
    graph.write_text(
        f"name: t\nnamespace: {NS}\nexternal: [cmd/safe]\nready_timeout_s: 120\nnodes:\n"
        f"  - {{id: sim_a, service: sim, config: {cfg}, restart: {{policy: on-failure, max_restarts: 3, backoff_s: 0.2, backoff_max_s: 1.0}}}}\n"
        f"  - {{id: sim_b, service: sim, config: {cfg}}}\n"
    )
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "zenav.cli",
            "launch",
            str(graph),
            "--connect",
            endpoint,
            "--log-dir",
            str(tmp_path / "logs"),
            "--status-every",
            "1",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    try:
        _wait(lambda: keys.alive(NS, "sim_a") in zbus.alive(keys.alive_all(NS)), 120, "sim_a token")
        kids = _wait(
            lambda: _children_of(proc.pid) if len(_children_of(proc.pid)) == 2 else None,
            30,
            "two children",
        )
        victim = next(pid for pid, name in kids.items() if name == "sim_a")
        os.kill(victim, signal.SIGKILL)
        new = _wait(
            lambda: [p for p, n in _children_of(proc.pid).items() if n == "sim_a" and p != victim],
            60,
            "restart",
        )
        _wait(
            lambda: keys.alive(NS, "sim_a") in zbus.alive(keys.alive_all(NS)),
            120,
            "sim_a token after restart",
        )
        pids = set(_children_of(proc.pid)) | set(new)
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=30)
        assert proc.returncode == 0, out
        assert "restarting" in out and "stopped" in out
        time.sleep(0.5)
        alive = [
            p
            for p in pids
            if Path(f"/proc/{p}").exists()
            and "zombie" not in Path(f"/proc/{p}/status").read_text().lower()
        ]
        assert alive == [], f"children left: {alive}"
        assert (tmp_path / "logs" / "sim_a.log").read_text().count("--- start") == 2
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def test_launcher_names_the_service_that_does_not_come_up(tmp_path: Path, endpoint: str) -> None:
    cfg = tmp_path / "sim.yaml"
    cfg.write_text("backend: fast\nscenario: no_such_scenario\n")
    graph = tmp_path / "g.yaml"
    graph.write_text(
        f"name: t\nexternal: [cmd/safe]\nready_timeout_s: 60\nnodes:\n  - {{id: broken, service: sim, config: {cfg}, restart: {{policy: never}}}}\n"
    )
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "zenav.cli",
            "launch",
            str(graph),
            "--connect",
            endpoint,
            "--log-dir",
            str(tmp_path / "logs"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 1
    assert "did not come up: broken" in r.stdout and "no_such_scenario" in r.stdout


@pytest.mark.parametrize(
    "cmd",
    [
        ["--help"],
        ["launch", "--help"],
        ["graph", "launch/sim.yaml"],
        ["graph", "launch/sim_only.yaml"],
    ],
)
def test_cli_answers(cmd: list[str]) -> None:
    r = subprocess.run(
        [sys.executable, "-m", "zenav.cli", *cmd], capture_output=True, text=True, timeout=60
    )
    assert r.returncode == 0 and r.stdout


def test_composed_process_hosts_services_that_talk_inside_it(tmp_path: Path, endpoint: str) -> None:
    """Nodes naming one ``process`` run in one OS process: both tokens come up, perception's
    output reaches the planner inside it (a sub-goal comes back for the scan's tick), the
    status table shows both on one pid, and a crash restarts them together."""
    from zenav.launch.graph import load_graph
    from zenav.launch.runner import Launcher
    from zenav.msg import Goal, Subgoal, encode
    from zenav.sim.robot import load_robot
    from zenav.testing import Inbox

    graph = tmp_path / "g.yaml"
    graph.write_text(
        f"name: t\nnamespace: {NS}\nexternal: [scan, odom, goal]\nready_timeout_s: 120\nnodes:\n"
        "  - {id: perception, service: perception, process: brain,"
        " restart: {policy: always, backoff_s: 0.2}}\n"
        "  - {id: highlevel, service: highlevel, process: brain, args: [--set, policy=direct],"
        " restart: {policy: always, backoff_s: 0.2}}\n"
    )
    g = load_graph(graph)
    rb = load_robot("sim")
    with Launcher(g, log_dir=tmp_path / "logs", console=None, connect=[endpoint]) as launcher:
        launcher.wait_ready()
        bus = launcher.bus
        assert bus is not None
        pids = launcher.pids()
        assert list(pids) == ["brain"]
        rows = [r.split() for r in launcher.table().splitlines()[1:]]
        assert [r[0] for r in rows] == ["perception", "highlevel"]
        assert rows[0][3] == rows[1][3] == str(pids["brain"])
        sub = Inbox(bus, keys.key(NS, keys.SUBGOAL), Subgoal)
        seqs = itertools.count(1)

        def tick(seq: int) -> Subgoal | None:
            """One tick; its sub-goal once the goal is in (a tick before the goal arrived is
            answered on its odometry with an inactive one: then try the next tick)."""
            bus.put(keys.key(NS, keys.GOAL), encode(Goal(x=3.0, y=0.0, id=1)))
            ranges = np.full(rb.lidar_beams, np.inf, np.float32)
            bus.put(
                keys.key(NS, keys.ODOM),
                encode(Odom(x=0, y=0, yaw=0, v=0, w=0, stamp=0.1 * seq, seq=seq)),
            )
            bus.put(keys.key(NS, keys.SCAN), encode(rb.scan_message(ranges, 0.1 * seq, seq)))
            got = sub.wait_for(lambda m: m.seq == seq, timeout=30)
            return got if got.active else None

        # a new goal's first sub-goal needs the tick's LOMap: perception reached the planner
        got = _wait(lambda: _try(tick, next(seqs)), 60, "an active sub-goal")
        assert got.active and got.x > 0.0
        os.kill(pids["brain"], signal.SIGKILL)
        _wait(
            lambda: launcher.poll() or launcher.pids().get("brain", pids["brain"]) != pids["brain"],
            30,
            "restart",
        )
        launcher.wait_ready()
        assert _wait(lambda: _try(tick, next(seqs)), 60, "a sub-goal after the restart").active
        assert (tmp_path / "logs" / "brain.log").read_text().count("--- start") == 2


def _try(fn, *args):  # type: ignore[no-untyped-def]
    try:
        return fn(*args)
    except TimeoutError:
        return None


def test_composed_process_refuses_a_bad_node(tmp_path: Path, endpoint: str) -> None:
    """A composed process checks every node before it opens Zenoh: a config that does not load
    or an unknown service ends it with the node named, and nothing starts."""
    import json

    bad = tmp_path / "perception.yaml"
    bad.write_text("lomap_resolution: fine\n")
    good = {"id": "highlevel", "service": "highlevel", "argv": ["--set", "policy=direct"]}
    base = [sys.executable, "-m", "zenav.launch.compose", "--connect", endpoint]
    r = subprocess.run(
        [
            *base,
            "--node",
            json.dumps(
                {"id": "perception", "service": "perception", "argv": ["--config", str(bad)]}
            ),
            "--node",
            json.dumps(good),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and str(bad) in r.stderr and "lomap_resolution" in r.stderr
    assert "running" not in r.stderr
    r = subprocess.run(
        [*base, "--node", json.dumps({"id": "x", "service": "nosuch"}), "--node", json.dumps(good)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode != 0 and "unknown service 'nosuch'" in r.stderr
