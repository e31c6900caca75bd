"""Recording to MCAP, replay, and the viewer's data path."""

from __future__ import annotations

import contextlib
import math
import queue
import time
from pathlib import Path

import numpy as np
from mcap.reader import make_reader

from zenav import keys
from zenav.bus.zenoh_bus import ZenohBus
from zenav.launch.graph import load_graph
from zenav.launch.runner import Launcher
from zenav.msg import (
    EpisodeReply,
    EpisodeRequest,
    Goal,
    LoMap,
    NavStatus,
    Odom,
    SafetyEvent,
    Scan,
    SimTruth,
    Subgoal,
    decode,
    encode,
)
from zenav.perception.core import load_perception_config
from zenav.testing import Inbox, query_one
from zenav.viz.frames import ViewerState, frame_data, to_foxglove
from zenav.viz.recorder import Recorder, channel_counts, read_mcap, replay

NS = "tb3"
PER_TICK = [
    keys.SCAN,
    keys.ODOM,
    keys.CLOCK,
    keys.SIM_TRUTH,
    keys.LOMAP,
    keys.OBSTACLES,
    keys.CONGESTION,
    keys.SUBGOAL,
    keys.NAV_STATUS,
    keys.CMD_RAW,
    keys.CMD_SAFE,
]


def test_record_a_lockstep_run_and_replay_it_into_a_fresh_perception(
    tmp_path: Path, zbus: ZenohBus, start_service
) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "run.mcap"
    g = load_graph("launch/sim.yaml")
    nodes = [n for n in g.nodes if n.id != "oracle"]
    with Launcher(
        g,
        nodes,
        log_dir=tmp_path / "logs",
        console=None,
        extra_args={
            "sim": [
                "--set",
                "backend=fast",
                "--set",
                "autostart=false",
                "--set",
                "lockstep_timeout_s=30",
            ]
        },
    ) as L:
        L.wait_ready(timeout=180)
        bus = L.bus
        assert bus is not None
        rec = Recorder(bus, [keys.everything(NS)], out)
        status: queue.SimpleQueue[NavStatus] = queue.SimpleQueue()
        bus.subscribe(keys.key(NS, keys.NAV_STATUS), lambda k, p: status.put(decode(p, NavStatus)))
        for _ in range(5):
            bus.put(keys.key(NS, keys.GOAL), encode(Goal(x=10.5, y=4.5, id=1)))
            time.sleep(0.2)
        assert query_one(
            bus,
            keys.key(NS, keys.SIM_EPISODE),
            EpisodeRequest(op="reset", scenario="home1", task=0, seed=2),
            EpisodeReply,
        ).ok
        deadline, state = time.monotonic() + 180, ""
        while state != "reached" and time.monotonic() < deadline:
            with contextlib.suppress(queue.Empty):
                state = status.get(timeout=1.0).state
        query_one(bus, keys.key(NS, keys.SIM_EPISODE), EpisodeRequest(op="stop"), EpisodeReply)
        time.sleep(1.5)  # the last tick drains through the graph
        counts = rec.close()
    assert state == "reached"
    # read back with the mcap library: every per-tick channel, the same number of messages
    got = channel_counts(out)
    ticks = got[keys.key(NS, keys.SCAN)]
    assert ticks > 50
    for topic in PER_TICK:
        assert got[keys.key(NS, topic)] == ticks, topic
    assert got == dict(counts)
    with out.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    encodings = {c.message_encoding for c in summary.channels.values()}
    schemas = {s.name for s in summary.schemas.values()}
    assert encodings == {"msgpack"} and "zenav.scan" in schemas
    # replay the scans into a fresh perception service: it reproduces the recorded outputs
    recorded = {
        decode(r.payload, LoMap).seq: decode(r.payload, LoMap)
        for r in read_mcap(out, [keys.key(NS, keys.LOMAP)])
    }
    lomaps = Inbox(zbus, keys.key(NS, keys.LOMAP), LoMap)
    start_service("perception")
    sent = replay(zbus, out, rate=5.0, keys=[keys.key(NS, keys.SCAN)])  # 5x real time
    assert sent == ticks
    for _ in range(sent):
        m = lomaps.get(timeout=30)
        ref = recorded[m.seq]
        assert (
            np.array_equal(m.grids, ref.grids)
            and np.array_equal(m.mask, ref.mask)
            and m.stamp == ref.stamp
        )


def test_viewer_frame_headless() -> None:
    pcfg = load_perception_config()
    st = ViewerState()
    r = np.full(1080, 3.0, np.float32)
    r[:10] = np.inf
    st.update(
        Scan(
            ranges=r,
            angle_min=-math.pi,
            angle_increment=2 * math.pi / 1080,
            range_min=0.3,
            range_max=6.0,
            stamp=1.0,
            seq=10,
        )
    )
    for k, x in enumerate((1.0, 1.5, 2.0)):
        st.update(Odom(x=x, y=2.0, yaw=0.3, v=0.5, w=0.0, stamp=1.0 + k, seq=10 + k))
    mask = np.zeros(225, bool)
    mask[[3, 50, 200]] = True
    grid = np.full((1, pcfg.lomap_size, pcfg.lomap_size), 2, np.uint8)
    grid[0, 0, 0] = 1
    st.update(
        LoMap(
            grids=grid,
            resolution=pcfg.lomap_resolution,
            mask=mask,
            invalid_fraction=0.0,
            degraded=False,
            stamp=1.0,
            seq=10,
        )
    )
    st.update(
        Subgoal(
            x=4.0, y=2.5, sector=50, reason="new_goal", goal_id=1, active=True, stamp=1.0, seq=10
        )
    )
    st.update(
        SimTruth(
            x=2.0,
            y=2.0,
            yaw=0.3,
            pedestrians=np.array([[5, 5, 0, 1], [6, 5, 1, 0]], np.float32),
            in_collision=False,
            collisions=0,
            episode=1,
            stamp=1.0,
            seq=10,
        )
    )
    st.update(
        SafetyEvent(
            kind="slowdown",
            factor=0.5,
            ttc=0.8,
            reason="slowdown: contact predicted in 0.80 s",
            count=3,
            stamp=1.0,
            seq=10,
        )
    )
    frame = frame_data(st, pcfg, 0.2)
    assert set(frame) == {"/scan", "/tf", "/lomap", "/scene"}
    assert (
        len(frame["/scan"]["ranges"]) == 1080
        and frame["/scan"]["ranges"][0] == 0.0
        and frame["/scan"]["frame"] == "base_link"
    )
    assert frame["/tf"]["xyz"][0] == 2.0 and frame["/tf"]["child"] == "base_link"
    data = frame["/lomap"]["data"]
    assert len(data) == pcfg.lomap_size**2 and data[0] == 100 and data[1] == 50
    ents = {e["id"]: e for e in frame["/scene"]["entities"]}
    assert {"robot", "path", "subgoal", "pedestrians", "sector_mask", "safety"} <= set(ents)
    assert len(ents["sector_mask"]["spheres"]) == 3 and len(ents["pedestrians"]["cylinders"]) == 2
    assert len(ents["path"]["line"][0]) == 3 and "slowdown" in ents["safety"]["text"][0]
    # and as Foxglove messages: every topic encodes with its standard schema
    fox = to_foxglove(frame)
    names = {t: type(m).get_schema().name for t, m in fox.items()}
    assert names == {
        "/scan": "foxglove.LaserScan",
        "/tf": "foxglove.FrameTransform",
        "/lomap": "foxglove.Grid",
        "/scene": "foxglove.SceneUpdate",
    }
    assert all(len(m.encode()) > 0 for m in fox.values())


def test_viewer_service_comes_up_with_its_foxglove_server(zbus: ZenohBus, start_service) -> None:  # type: ignore[no-untyped-def]
    import socket

    from zenav.launch.runner import free_port

    port = free_port()
    svc = start_service("viewer", sets=[f"port={port}"])
    zbus.put(
        keys.key(NS, keys.ODOM), encode(Odom(x=1.0, y=2.0, yaw=0.0, v=0.0, w=0.0, stamp=0.0, seq=0))
    )
    with socket.create_connection(("127.0.0.1", port), timeout=10):
        pass  # the WebSocket server accepts connections
    time.sleep(0.3)
    assert svc.proc.poll() is None
    assert svc.stop() == 0
