"""End to end: the whole graph as processes, in lockstep, on home1."""

from __future__ import annotations

import queue
import time
from pathlib import Path

import numpy as np
import pytest

from zenav import keys
from zenav.launch.graph import load_graph
from zenav.launch.runner import Launcher
from zenav.msg import EpisodeReply, EpisodeRequest, Goal, NavStatus, SimTruth, decode, encode
from zenav.planning.highlevel import load_highlevel_config
from zenav.testing import query_one
from zenav.trace import TRACE_ENV, origins, read_traces, timeline

GOAL_WAIT_S = 1.0  # the goal is not part of the lockstep join: give it time to arrive


def _episode(
    launcher: Launcher, goal_id: int, seed: int, timeout: float = 240.0
) -> tuple[str, np.ndarray, int]:
    bus = launcher.bus
    assert bus is not None
    ns = launcher.graph.namespace
    query_one(bus, keys.key(ns, keys.SIM_EPISODE), EpisodeRequest(op="stop"), EpisodeReply)
    time.sleep(GOAL_WAIT_S)  # let the last tick of the previous episode drain through the graph
    truth: queue.SimpleQueue[SimTruth] = queue.SimpleQueue()
    status: queue.SimpleQueue[NavStatus] = queue.SimpleQueue()
    h1 = bus.subscribe(keys.key(ns, keys.SIM_TRUTH), lambda k, p: truth.put(decode(p, SimTruth)))
    h2 = bus.subscribe(keys.key(ns, keys.NAV_STATUS), lambda k, p: status.put(decode(p, NavStatus)))
    goal = (10.5, 4.5)  # home1 task 0
    t_end = time.monotonic() + GOAL_WAIT_S
    while time.monotonic() < t_end:
        bus.put(keys.key(ns, keys.GOAL), encode(Goal(x=goal[0], y=goal[1], id=goal_id)))
        time.sleep(0.2)
    rep = query_one(
        bus,
        keys.key(ns, keys.SIM_EPISODE),
        EpisodeRequest(op="reset", scenario="home1", task=0, seed=seed),
        EpisodeReply,
    )
    assert rep.ok
    poses: list[tuple[int, float, float]] = []
    state = "none"
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and state not in ("reached", "failed"):
        try:
            st = status.get(timeout=1.0)
            if st.goal_id == goal_id:
                state = st.state
        except queue.Empty:
            pass
        while True:
            try:
                tr = truth.get_nowait()
            except queue.Empty:
                break
            if tr.episode == rep.episode:
                poses.append((tr.seq, tr.x, tr.y))
    # the goal tick's truth may travel behind the status: hear the ticks after it too
    t_end = time.monotonic() + GOAL_WAIT_S
    while time.monotonic() < t_end:
        try:
            tr = truth.get(timeout=0.1)
        except queue.Empty:
            continue
        if tr.episode == rep.episode:
            poses.append((tr.seq, tr.x, tr.y))
    h1.undeclare()
    h2.undeclare()
    poses.sort()
    return state, np.array([(x, y) for _, x, y in poses]), rep.episode


def test_graph_reaches_the_goal_in_lockstep_and_repeats_exactly(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Two seeded episodes through the launched graph give the same trajectory; the graph runs
    traced (``$ZENAV_TRACE``), and the traces line up along the chain on one clock."""
    monkeypatch.setenv(TRACE_ENV, str(tmp_path / "trace"))
    g = load_graph("launch/sim.yaml")
    sim_args = [
        "--set",
        "backend=fast",
        "--set",
        "autostart=false",
        "--set",
        "lockstep_timeout_s=30",
    ]
    with Launcher(g, log_dir=tmp_path / "logs", console=None, extra_args={"sim": sim_args}) as L:
        L.wait_ready(timeout=180)
        state1, traj1, _ = _episode(L, 1, seed=3)
        state2, traj2, _ = _episode(L, 2, seed=3)
        # stop stepping before the graph stops, as `zenav eval --graph` ends its episodes.
        # Under load a service once in a while stopped only at its shutdown grace, with no
        # trace: a signal that interrupted its wait for an event left CPython's queue waiting
        # with no timeout (Service.stop now wakes the loop; tests/test_bus_service.py)
        bus = L.bus
        assert bus is not None
        ep = keys.key(g.namespace, keys.SIM_EPISODE)
        assert query_one(bus, ep, EpisodeRequest(op="stop"), EpisodeReply).ok
    assert state1 == "reached", state1
    assert state2 == "reached"
    assert len(traj1) > 50
    # How many ticks after the goal this test still hears depends on the machine's load (the
    # sim keeps stepping while the status travels); the episodes agree up to the goal tick.
    tol = load_highlevel_config().goal_tolerance
    arrived = [int(np.flatnonzero(np.hypot(*(t - (10.5, 4.5)).T) < tol)[0]) for t in (traj1, traj2)]
    assert arrived[0] == arrived[1] > 50, arrived
    k = arrived[0] + 1
    assert np.allclose(traj1[:k], traj2[:k], atol=1e-9)
    _check_trace(tmp_path / "trace", {n.id for n in g.nodes}, tmp_path / "logs")


def _check_trace(d: Path, services: set[str], logs: Path) -> None:
    """Every service wrote its trace when it stopped (the message shows the log of one that
    did not); the second episode's ticks start over (the timeline refuses the two together);
    within the first, every stage's median comes after the one it waits for, scan to safe
    command and back to the sim."""
    traces = read_traces(d)
    missing = sorted(services - set(traces))
    tails = {m: p.read_text()[-3000:] if (p := logs / f"{m}.log").exists() else "" for m in missing}
    assert not missing, tails
    assert set(traces) == services
    with pytest.raises(ValueError, match="several episodes"):
        origins(traces, keys.SCAN)
    restart = [e[3] for e in traces["sim"] if e[:3] == ("pub", keys.SCAN, 0)][-1]
    first = {s: [e for e in ev if e[3] < restart] for s, ev in traces.items()}
    rows = timeline(first, origins(first, keys.SCAN))
    at = {(r["service"], r["kind"], r["topic"]): r["median"] for r in rows}
    # the control path (the low level encodes the obstacles from the scan it reads for its
    # crowd switch), and perception beside it
    control = [
        ("sim", "pub", keys.SCAN),
        ("lowlevel", "recv", keys.SCAN),
        ("lowlevel", "start", keys.SCAN),
        ("lowlevel", "pub", keys.CMD_RAW),
        ("safety", "recv", keys.CMD_RAW),
        ("safety", "pub", keys.CMD_SAFE),
        ("sim", "recv", keys.CMD_SAFE),
        ("sim", "end", keys.CMD_SAFE),
    ]
    maps = [
        ("sim", "pub", keys.SCAN),
        ("perception", "recv", keys.SCAN),
        ("perception", "start", keys.SCAN),
        ("perception", "pub", keys.CONGESTION),
        ("perception", "pub", keys.LOMAP),
    ]
    for chain in (control, maps):
        medians = [at[c] for c in chain]
        assert medians == sorted(medians), list(zip(chain, medians, strict=True))
