"""Per-service integration tests over real Zenoh: perception, oracle, highlevel, lowlevel."""

from __future__ import annotations

import dataclasses
import math
import os
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from zenav import keys
from zenav.bus.zenoh_bus import ZenohBus
from zenav.config import ROOT
from zenav.msg import (
    Congestion,
    Goal,
    LoMap,
    NavStatus,
    Obstacles,
    Odom,
    OracleReply,
    OracleRequest,
    Scan,
    ServiceStatus,
    Subgoal,
    Twist,
    encode,
)
from zenav.perception.core import Perception, load_perception_config
from zenav.planning.oracle import Oracle, load_oracle_config
from zenav.testing import Inbox, query_one
from zenav.worlds.scenario import load_scenario

NS = "tb3"
K = lambda topic: keys.key(NS, topic)  # noqa: E731


def wall_scan(seq: int, dist: float = 2.0, stamp: float = 0.0) -> Scan:
    ang = -math.pi + np.arange(1080) * 2 * math.pi / 1080
    r = np.full(1080, np.inf, np.float32)
    front = np.abs(ang) < 1.0
    r[front] = (dist / np.cos(ang[front])).astype(np.float32)
    r[r > 6.0] = np.inf
    return Scan(
        ranges=r,
        angle_min=-math.pi,
        angle_increment=2 * math.pi / 1080,
        range_min=0.3,
        range_max=6.0,
        stamp=stamp,
        seq=seq,
    )


def thread_policies(pid: int) -> list[int]:
    """The scheduling policy of each thread of a process (Linux: field 41 of its stat)."""
    out = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        stat = (task / "stat").read_text()
        out.append(int(stat[stat.rindex(")") + 2 :].split()[38]))
    return out


def test_perception_service(zbus: ZenohBus, start_service) -> None:  # type: ignore[no-untyped-def]
    lom, obs, con = (
        Inbox(zbus, K(keys.LOMAP), LoMap),
        Inbox(zbus, K(keys.OBSTACLES), Obstacles),
        Inbox(zbus, K(keys.CONGESTION), Congestion),
    )
    status = Inbox(zbus, keys.status(NS, "perception"), ServiceStatus)
    sp = start_service("perception")
    scan = wall_scan(5, stamp=0.5)
    zbus.put(K(keys.SCAN), encode(scan))
    m, o, c = lom.get(), obs.get(), con.get()
    assert m.seq == o.seq == c.seq == 5 and m.stamp == 0.5
    # the maps came from the worker thread at idle priority (config/services/perception.yaml)
    assert os.SCHED_IDLE in thread_policies(sp.proc.pid)
    ref = Perception(load_perception_config()).process(
        scan.ranges, scan.angle_min, scan.angle_increment, scan.range_min, scan.range_max
    )
    assert np.array_equal(m.grids[0], ref.lomap) and np.array_equal(m.mask, ref.mask)
    assert math.isclose(c.congestion, ref.congestion, rel_tol=1e-9) and np.array_equal(
        o.points, ref.points
    )
    assert o.points[-1, 0] == pytest.approx(2.0, abs=0.01)  # the nearest obstacle is last
    # a garbage scan: counted, dropped, no output
    zbus.put(K(keys.SCAN), b"\x01\x02garbage")
    st = status.wait_for(lambda s: s.dropped >= 1, timeout=15)
    assert st.dropped == 1
    assert lom.drain() == [] and obs.drain() == []
    # a mostly-unknown scan is published, flagged degraded
    bad = np.full(1080, np.nan, np.float32)
    zbus.put(
        K(keys.SCAN),
        encode(
            Scan(
                ranges=bad,
                angle_min=-math.pi,
                angle_increment=2 * math.pi / 1080,
                range_min=0.3,
                range_max=6.0,
                stamp=0.6,
                seq=6,
            )
        ),
    )
    assert lom.get().degraded and obs.get().degraded


def test_perception_service_in_real_time_answers_each_scan_after_its_defer(  # type: ignore[no-untyped-def]
    zbus: ZenohBus, start_service
) -> None:
    """In real time perception puts each scan off by ``realtime_defer_s`` (the control path
    first), and still answers every one, in order, with what it answers at once in lockstep."""
    lom, con = Inbox(zbus, K(keys.LOMAP), LoMap), Inbox(zbus, K(keys.CONGESTION), Congestion)
    start_service("perception", sets=["mode=realtime", "realtime_defer_s=0.05"])
    scans = [wall_scan(k, dist=1.0 + 0.5 * k, stamp=0.1 * k) for k in (1, 2, 3)]
    for scan in scans:
        zbus.put(K(keys.SCAN), encode(scan))
    core = Perception(load_perception_config())
    for scan in scans:
        m, c = lom.get(), con.get()
        ref = core.process(
            scan.ranges, scan.angle_min, scan.angle_increment, scan.range_min, scan.range_max
        )
        assert m.seq == c.seq == scan.seq
        assert np.array_equal(m.grids[0], ref.lomap) and c.congestion == ref.congestion


def test_perception_service_refuses_a_defer_beyond_a_scan_period() -> None:
    from services.perception import PerceptionServiceConfig

    with pytest.raises(ValueError, match="realtime_defer_s"):
        PerceptionServiceConfig(realtime_defer_s=0.2)
    with pytest.raises(ValueError, match="mode"):
        PerceptionServiceConfig(mode="fast")  # type: ignore[arg-type]


def test_oracle_service(zbus: ZenohBus, start_service) -> None:  # type: ignore[no-untyped-def]
    start_service("oracle")
    req = OracleRequest(scenario="home1", start=np.array([1.0, 4.5]), goal=np.array([10.5, 4.5]))
    rep = query_one(zbus, keys.oracle(), req, OracleReply, timeout=60)
    assert rep.ok and rep.length == pytest.approx(9.5, rel=0.01) and rep.path.shape[1] == 2
    ref = Oracle(load_oracle_config()).shortest(load_scenario("home1"), (1.0, 4.5), (10.5, 4.5))
    assert rep.astar_length == pytest.approx(ref.astar_length)
    bad = query_one(
        zbus,
        keys.oracle(),
        OracleRequest(scenario="nowhere", start=np.zeros(2), goal=np.ones(2)),
        OracleReply,
    )
    assert not bad.ok and "nowhere" in bad.error


def _hl_tick(
    zbus: ZenohBus, seq: int, t: float, x: float, d_u: float = 0.5, with_map: bool = True
) -> None:
    """One tick of perception and odometry, in perception's order (the map last)."""
    pcfg = load_perception_config()
    free = np.zeros((1, pcfg.lomap_size, pcfg.lomap_size), np.uint8)
    zbus.put(
        K(keys.CONGESTION),
        encode(Congestion(congestion=1.0, update_distance=d_u, stamp=t, seq=seq)),
    )
    zbus.put(K(keys.ODOM), encode(Odom(x=x, y=0.0, yaw=0.0, v=0.0, w=0.0, stamp=t, seq=seq)))
    if with_map:
        lomap = LoMap(
            grids=free,
            resolution=pcfg.lomap_resolution,
            mask=np.ones(225, bool),
            invalid_fraction=0.0,
            degraded=False,
            stamp=t,
            seq=seq,
        )
        zbus.put(K(keys.LOMAP), encode(lomap))


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_highlevel_service_update_rule(zbus: ZenohBus, start_service, tmp_path, mode: str) -> None:  # type: ignore[no-untyped-def]
    """The paper's update rule through the service; in real time, each tick's odometry taken
    ``realtime_defer_s`` after it arrives, with the same answers."""
    sub, nav = Inbox(zbus, K(keys.SUBGOAL), Subgoal), Inbox(zbus, K(keys.NAV_STATUS), NavStatus)
    # the direct policy clipping goals to 6 m makes every sub-goal's place known in advance
    core = yaml.safe_load((ROOT / "config/highlevel.yaml").read_text())
    core["direct_range"] = 6.0
    (tmp_path / "highlevel.yaml").write_text(yaml.safe_dump(core))
    sets = ["policy=direct", f"highlevel={tmp_path / 'highlevel.yaml'}", f"mode={mode}"]
    start_service("highlevel", sets=[*sets, "realtime_defer_s=0.05"])
    zbus.put(K(keys.GOAL), encode(Goal(x=20.0, y=0.0, id=3)))
    time.sleep(1.5)  # the goal is not part of the lockstep join: give it ample time to arrive
    _hl_tick(zbus, 0, 0.0, 0.0)
    s = sub.get()
    assert (
        s.seq == 0
        and s.reason == "new_goal"
        and s.active
        and s.goal_id == 3
        and s.x == pytest.approx(6.0)
    )
    assert nav.get().state == "navigating"
    # 1 m from the sub-goal, d_u 0.5: hold, answered from congestion and odometry alone
    _hl_tick(zbus, 1, 0.1, 5.0, with_map=False)
    s = sub.get()
    assert s.seq == 1 and s.reason == "hold" and s.x == pytest.approx(6.0)
    _hl_tick(zbus, 2, 0.2, 5.6)  # 0.4 m < d_u: a new one
    s = sub.get()
    assert s.reason == "reached" and s.x == pytest.approx(11.6)
    _hl_tick(zbus, 3, 30.1, 5.6)  # 30 s of sim time without reaching it
    assert sub.get().reason == "hold"
    _hl_tick(zbus, 4, 30.3, 5.6)
    assert sub.get().reason == "timeout"
    # 6 m from the new sub-goal, beyond any d_u: answered on the odometry alone, and the
    # tick's congestion arriving after it does not answer the tick twice
    zbus.put(K(keys.ODOM), encode(Odom(x=5.6, y=0.0, yaw=0.0, v=0.0, w=0.0, stamp=30.4, seq=5)))
    s = sub.get()
    assert s.seq == 5 and s.reason == "hold" and s.x == pytest.approx(11.6)
    zbus.put(
        K(keys.CONGESTION),
        encode(Congestion(congestion=1.0, update_distance=0.5, stamp=30.4, seq=5)),
    )
    _hl_tick(zbus, 6, 30.5, 5.7)
    assert sub.get().seq == 6


def test_lowlevel_service(zbus: ZenohBus, start_service) -> None:  # type: ignore[no-untyped-def]
    cmd = Inbox(zbus, K(keys.CMD_RAW), Twist)
    status = Inbox(zbus, keys.status(NS, "lowlevel"), ServiceStatus)
    start_service("lowlevel", sets=["policy=dwa"])
    open_scan = wall_scan(0, dist=math.inf)  # nothing in range
    for seq, active in ((0, True), (1, False)):
        zbus.put(K(keys.SCAN), encode(open_scan.replace(seq=seq)))
        zbus.put(
            K(keys.ODOM),
            encode(Odom(x=0.0, y=0.0, yaw=0.0, v=0.3, w=0.0, stamp=0.1 * seq, seq=seq)),
        )
        zbus.put(
            K(keys.SUBGOAL),
            encode(
                Subgoal(
                    x=3.0,
                    y=0.0,
                    sector=-1,
                    reason="final",
                    goal_id=1,
                    active=active,
                    stamp=0.1 * seq,
                    seq=seq,
                )
            ),
        )
    a, b = cmd.get(), cmd.get()
    assert a.seq == 0 and a.v > 0.3 and abs(a.w) < 0.2  # straight ahead, speeding up
    assert b.seq == 1 and (b.v, b.w) == (0.0, 0.0)  # nothing to drive to: stop
    zbus.put(K(keys.SCAN), b"not a scan")
    assert status.wait_for(lambda s: s.dropped >= 1, timeout=15).dropped == 1
    # a wall right ahead: no forward motion into it
    zbus.put(K(keys.SCAN), encode(wall_scan(2, dist=0.35)))
    zbus.put(K(keys.ODOM), encode(Odom(x=0.0, y=0.0, yaw=0.0, v=0.0, w=0.0, stamp=0.2, seq=2)))
    zbus.put(
        K(keys.SUBGOAL),
        encode(
            Subgoal(
                x=3.0, y=0.0, sector=-1, reason="final", goal_id=1, active=True, stamp=0.2, seq=2
            )
        ),
    )
    c = cmd.get()
    assert c.seq == 2 and c.v < 0.1 and (c.v < 0.01 or abs(c.w) > 0.3)  # creeps away or turns


def test_safety_service_lockstep(zbus: ZenohBus, start_service) -> None:  # type: ignore[no-untyped-def]
    from zenav.msg import SafeTwist, SafetyEvent

    out, ev = (
        Inbox(zbus, K(keys.CMD_SAFE), SafeTwist),
        Inbox(zbus, K(keys.SAFETY_EVENT), SafetyEvent),
    )
    start_service("safety")
    odom = Odom(x=0.0, y=0.0, yaw=0.0, v=0.5, w=0.0, stamp=0.0, seq=0)
    open_scan = wall_scan(0, dist=math.inf)  # nothing in range
    zbus.put(K(keys.SCAN), encode(open_scan))
    zbus.put(K(keys.ODOM), encode(odom))
    zbus.put(K(keys.CMD_RAW), encode(Twist(v=0.5, w=0.1, stamp=0.0, seq=0)))
    a = out.get()
    assert (a.seq, a.v, a.w, a.factor) == (0, 0.5, 0.1, 1.0)
    # a wall 0.4 m ahead: stop, keep the turn, publish the event
    zbus.put(K(keys.SCAN), encode(wall_scan(1, dist=0.4, stamp=0.1)))
    zbus.put(K(keys.ODOM), encode(odom.replace(stamp=0.1, seq=1)))
    zbus.put(K(keys.CMD_RAW), encode(Twist(v=0.8, w=0.3, stamp=0.1, seq=1)))
    b = out.get()
    assert b.seq == 1 and b.v == 0.0 and b.w == 0.3 and b.factor == 0.0 and "stop" in b.reason
    e = ev.get()
    assert e.kind == "stop" and e.count == 1 and 0 < e.ttc < 0.4
    # odometry far older than the command: stale -> stop
    zbus.put(K(keys.SCAN), encode(open_scan.replace(stamp=5.0, seq=2)))
    zbus.put(K(keys.ODOM), encode(odom.replace(stamp=1.0, seq=2)))
    zbus.put(K(keys.CMD_RAW), encode(Twist(v=0.5, w=0.0, stamp=5.0, seq=2)))
    c = out.get()
    assert (c.v, c.w) == (0.0, 0.0) and "odom" in c.reason and ev.get().kind == "stale"


def test_safety_service_guards_the_robot_it_is_told(zbus: ZenohBus, start_service) -> None:  # type: ignore[no-untyped-def]
    """``robot=turtlebot3_burger``: the filter holds the command to the Burger's limits (as
    its driver would, curvature kept) and predicts that: a wall 0.35 m ahead, at 0.22 m/s and
    the Burger's 0.105 m radius, is contact in 0.89 s, so the slowdown zone halves the speed.
    For the sim robot the same command stops (contact in 0.12 s at 0.8 m/s)."""
    from zenav.msg import SafeTwist
    from zenav.sim.robot import load_robot

    burger = load_robot("turtlebot3_burger")
    out = Inbox(zbus, K(keys.CMD_SAFE), SafeTwist)
    start_service("safety", sets=["robot=turtlebot3_burger"])
    zbus.put(K(keys.SCAN), encode(wall_scan(0, dist=0.35)))
    zbus.put(K(keys.ODOM), encode(Odom(x=0.0, y=0.0, yaw=0.0, v=0.0, w=0.0, stamp=0.0, seq=0)))
    zbus.put(K(keys.CMD_RAW), encode(Twist(v=0.8, w=0.4, stamp=0.0, seq=0)))
    a = out.get()
    assert a.v == pytest.approx(0.5 * burger.v_max) and a.w == pytest.approx(0.5 * 0.11)
    assert a.factor == 0.5 and "slowdown" in a.reason


def _open_tick(
    zbus: ZenohBus,
    seq: int,
    v: float = 0.3,
    scan_nan: float = 0.0,
    stamp: float | None = None,
    obstacles: bool = False,
    degraded: bool = False,
) -> None:
    """One tick's sensors, nothing in range: scan (its first ``scan_nan`` of beams unknown),
    perception's encoding of it when ``obstacles``, and odometry at rest at the origin."""
    t = 0.1 * seq if stamp is None else stamp
    scan = wall_scan(seq, dist=100.0, stamp=t)
    if scan_nan:
        r = scan.ranges.copy()
        r[: int(scan_nan * len(r))] = np.nan
        scan = dataclasses.replace(scan, ranges=r)
    zbus.put(K(keys.SCAN), encode(scan))
    if obstacles:
        pooled = np.full(36, 6.0, np.float32)
        points = np.zeros((0, 2), np.float32)
        msg = Obstacles(pooled=pooled, points=points, degraded=degraded, stamp=t, seq=seq)
        zbus.put(K(keys.OBSTACLES), encode(msg))
    zbus.put(K(keys.ODOM), encode(Odom(x=0.0, y=0.0, yaw=0.0, v=v, w=0.0, stamp=t, seq=seq)))


def _subgoal(
    zbus: ZenohBus, seq: int, sub: tuple[float, float], stamp: float | None = None
) -> None:
    t = 0.1 * seq if stamp is None else stamp
    msg = Subgoal(
        x=sub[0], y=sub[1], sector=-1, reason="final", goal_id=1, active=True, stamp=t, seq=seq
    )
    zbus.put(K(keys.SUBGOAL), encode(msg))


def test_lowlevel_service_runs_the_learned_policy(zbus: ZenohBus, start_service) -> None:  # type: ignore[no-untyped-def]
    """policy: cpo reads the scan for its crowd switch and encodes the obstacles from it (no
    perception message needed): an open field and a sub-goal 3 m ahead give a forward command;
    the sub-goal to the left turns it left; a degraded or unknown scan stops it."""
    cmd = Inbox(zbus, K(keys.CMD_RAW), Twist)
    start_service("lowlevel", sets=["policy=cpo"])

    def tick(seq: int, sub: tuple[float, float], v: float = 0.3, scan_nan: float = 0.0) -> Twist:
        _open_tick(zbus, seq, v=v, scan_nan=scan_nan)
        _subgoal(zbus, seq, sub)
        return cmd.get()

    a = tick(0, (3.0, 0.0))
    assert a.seq == 0 and a.v > 0.2 and abs(a.w) < 0.5
    b = tick(1, (0.0, 3.0), v=0.0)
    assert b.w > 0.3  # turn toward the sub-goal on the left
    c = tick(2, (3.0, 0.0), scan_nan=0.5)  # half the beams unknown: degraded
    assert (c.seq, c.v, c.w) == (2, 0.0, 0.0)
    d = tick(3, (3.0, 0.0), scan_nan=1.0)
    assert (d.v, d.w) == (0.0, 0.0)


def test_lowlevel_service_reads_perception_without_the_crowd_model(  # type: ignore[no-untyped-def]
    zbus: ZenohBus, start_service, tmp_path: Path
) -> None:
    """A learned policy that does not read the scan (no crowd model, no progress watchdog)
    waits for perception's obstacle encoding, and a degraded one stops it."""
    base = yaml.safe_load((ROOT / "config/lowlevel.yaml").read_text())
    base["crowd"]["models"] = {}
    base["watchdog"]["enabled"] = False
    for k, f in base["models"].items():
        base["models"][k] = str(ROOT / f)
    (tmp_path / "lowlevel.yaml").write_text(yaml.safe_dump(base))
    cmd = Inbox(zbus, K(keys.CMD_RAW), Twist)
    start_service("lowlevel", sets=["policy=cpo", f"lowlevel={tmp_path / 'lowlevel.yaml'}"])
    _open_tick(zbus, 0, obstacles=True)
    _subgoal(zbus, 0, (3.0, 0.0))
    a = cmd.get()
    assert a.seq == 0 and a.v > 0.2 and abs(a.w) < 0.5
    _open_tick(zbus, 1, obstacles=True, degraded=True)  # the scan itself is fine
    _subgoal(zbus, 1, (3.0, 0.0))
    b = cmd.get()
    assert (b.seq, b.v, b.w) == (1, 0.0, 0.0)


def test_lowlevel_service_realtime_acts_on_the_newest_subgoal(  # type: ignore[no-untyped-def]
    zbus: ZenohBus, start_service
) -> None:
    """Real time: a tick is its scan and odometry with the newest sub-goal, whichever tick
    that answered; with none yet, or one further than subgoal_max_age_s from the tick (older,
    or another episode's), the robot stands still and the status names the stale sub-goal."""
    cmd = Inbox(zbus, K(keys.CMD_RAW), Twist)
    status = Inbox(zbus, keys.status(NS, "lowlevel"), ServiceStatus)
    start_service("lowlevel", sets=["policy=dwa", "mode=realtime", "subgoal_max_age_s=0.5"])
    _open_tick(zbus, 0)
    a = cmd.get()
    assert (a.seq, a.v, a.w) == (0, 0.0, 0.0)  # nothing to drive to yet
    _subgoal(zbus, 0, (3.0, 0.0))
    status.wait_for(lambda s: s.received >= 3, timeout=15)  # scan, odom, sub-goal
    _open_tick(zbus, 1)  # no sub-goal of tick 1: the one of tick 0 serves
    b = cmd.get()
    assert b.seq == 1 and b.v > 0.3 and abs(b.w) < 0.2
    _open_tick(zbus, 2, stamp=1.0)  # 1 s after the sub-goal's tick: the high level is gone
    c = cmd.get()
    assert (c.seq, c.v, c.w) == (2, 0.0, 0.0)
    st = status.wait_for(lambda s: "sub-goal" in s.last_error, timeout=15)
    assert "stopping" in st.last_error
    # one from far ahead of this tick's clock (another episode's) is no better
    _subgoal(zbus, 30, (3.0, 0.0), stamp=3.0)
    status.wait_for(lambda s: s.received >= 8, timeout=15)
    _open_tick(zbus, 3, stamp=1.1)
    d = cmd.get()
    assert (d.seq, d.v, d.w) == (3, 0.0, 0.0)


def test_lowlevel_service_realtime_runs_the_crowd_switch_after_the_command(  # type: ignore[no-untyped-def]
    zbus: ZenohBus, start_service
) -> None:
    """Real time with the learned policy: each tick's command comes out, and the crowd
    switch's look at the tick's scan, run after it from the loop, reports nothing wrong."""
    cmd = Inbox(zbus, K(keys.CMD_RAW), Twist)
    status = Inbox(zbus, keys.status(NS, "lowlevel"), ServiceStatus)
    start_service("lowlevel", sets=["policy=cpo", "mode=realtime"])
    _subgoal(zbus, 0, (3.0, 0.0))
    status.wait_for(lambda s: s.received >= 1, timeout=15)
    for seq in range(3):
        _open_tick(zbus, seq)
        a = cmd.get()
        assert a.seq == seq and a.v > 0.2 and abs(a.w) < 0.5
    st = status.wait_for(lambda s: s.received >= 7, timeout=15)
    assert st.dropped == 0 and not st.last_error


HIGHLEVEL = (
    "from services.highlevel import HighLevelService as S\n"
    "import dataclasses\n"
    "from zenav.planning.highlevel import load_highlevel_config, make_subgoal_policy\n"
    "cfg = load_highlevel_config()\n"
)
LOWLEVEL = (
    "from services.lowlevel import LowLevelService as S\n"
    "import dataclasses\n"
    "from zenav.policy.lowlevel import load_lowlevel_config, make_motion_policy\n"
    "from zenav.perception.core import load_perception_config\n"
    "cfg = load_lowlevel_config()\n"
)


@pytest.mark.parametrize(
    ("build", "loaded"),
    [
        (LOWLEVEL + "make_motion_policy(cfg, load_perception_config())", []),
        (
            LOWLEVEL + "cfg = dataclasses.replace(cfg, crowd=dataclasses.replace(cfg.crowd, "
            "models={}))\nmake_motion_policy(cfg, load_perception_config())",
            [],
        ),
        (  # the watchdog's DWA, scoring in numpy, as it drives
            LOWLEVEL + "from zenav.policy.watchdog import WatchdogConfig\n"
            "cfg = dataclasses.replace(cfg, watchdog=WatchdogConfig(enabled=True))\n"
            "p = make_motion_policy(cfg, load_perception_config())\n"
            "import numpy as np\n"
            "p.watchdog.fallback.dwa.calc_control(np.full(1080, 2.0), "
            "np.linspace(-np.pi, np.pi, 1080, endpoint=False), 0.3, 0.0, (3.0, 1.0))",
            [],
        ),
        (
            HIGHLEVEL + "make_subgoal_policy(dataclasses.replace(cfg, tie_margin=0.0))",
            [],
        ),
        (HIGHLEVEL + "make_subgoal_policy(cfg)", []),
    ],
    ids=[
        "lowlevel",
        "lowlevel-without-crowd-model",
        "lowlevel-with-watchdog",
        "highlevel-argmax",
        "highlevel",
    ],
)
def test_learned_planners_load_neither_torch_nor_numba(build: str, loaded: list[str]) -> None:
    """The learned planners' processes run their networks in numpy from safetensors files and
    never import torch (about 220 MB), nor numba (with LLVM and scipy, about 130 MB): the
    shipped low level's crowd switch runs the free-space test in numpy, and the shipped high
    level's tie-break (``tie_margin``) the local planner's Dijkstra. Service module and the
    policy, with and without the crowd model and the tie-break, in a fresh interpreter."""
    import subprocess
    import sys

    code = (
        f"import sys\n{build}\n"
        "print(sorted(m for m in ('torch', 'numba', 'scipy') if m in sys.modules))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == str(loaded), out.stdout


def test_bench_echo_service_returns_every_scan_through_the_runtime() -> None:
    """``zenav bench latency``'s runtime hop: every scan sent to the echo service (decoded,
    queued, handled and encoded by the service runtime) comes back; no timing is asserted."""
    from zenav.bench import zenoh_hop_floor

    hops, cpu_ms = zenoh_hop_floor("config/zenoh/local.json5", 5, 0.0, 1080 * 4, service=True)
    assert len(hops) == 5 and all(h > 0 for h in hops)
    assert cpu_ms >= 0.0  # the echo's CPU per round trip, from /proc (coarse: may read 0)


def test_bench_latency_times_both_modes_through_the_launched_graph(  # type: ignore[no-untyped-def]
    tmp_path: Path, monkeypatch
) -> None:
    """``zenav bench latency`` on a few ticks: the real-time graph, lockstep beside it and the
    in-process baseline each time every tick they were sent (a tick can be lost only by coming
    later than the next one), the hops start where each mode's lowlevel starts, and every
    service's memory is read; no timing is asserted. The passes' log folders go once they are
    done."""
    import tempfile

    from zenav.bench import LatencyBenchConfig, bench_latency

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    cfg = LatencyBenchConfig(ticks=6, warmup=3, composed="", compare_lockstep=True)
    res, md = bench_latency(cfg)
    assert not list(tmp_path.glob("zenav-bench-*"))
    lat = res["latency_ms"]
    assert res["mode"] == "realtime" and lat["inproc"]["n"] == cfg.ticks
    assert lat["graph"]["n"] + res["lost"] == cfg.ticks
    assert res["lockstep"]["latency_ms"]["n"] + res["lockstep"]["lost"] == cfg.ticks
    assert set(res["rss_mb"]) == {"perception", "highlevel", "lowlevel", "safety"}
    assert all(mb > 0 for mb in res["rss_mb"].values())
    assert "in lockstep, as evaluation runs it" in md and "in real time, as a robot" in md
