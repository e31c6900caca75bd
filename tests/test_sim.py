"""Both simulators: scan parity, trajectory parity, determinism, batching, the sim service."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from zenav import keys
from zenav.bus.zenoh_bus import ZenohBus
from zenav.msg import EpisodeReply, EpisodeRequest, Odom, SafeTwist, Scan, SimTruth
from zenav.sim.batch import BatchWorld
from zenav.sim.pybullet_world import PyBulletWorld
from zenav.sim.world import (
    FastWorld,
    _crossing,
    _free_points,
    in_sight,
    load_sim_config,
    sample_task,
)
from zenav.testing import Inbox, query_one
from zenav.worlds.scenario import load_scenario, scenario_from_dict


@pytest.fixture(scope="module")
def restaurant_worlds():  # type: ignore[no-untyped-def]
    sc = load_scenario("restaurant")
    cfg = load_sim_config()
    fast, pb = FastWorld(sc, cfg), PyBulletWorld(sc, cfg)
    yield fast, pb
    pb.close()


def _compare(a: np.ndarray, b: np.ndarray, rmax: float) -> np.ndarray:
    return np.abs(np.where(np.isfinite(a), a, rmax) - np.where(np.isfinite(b), b, rmax))


def test_scans_agree_between_backends(restaurant_worlds) -> None:  # type: ignore[no-untyped-def]
    fast, pb = restaurant_worlds
    rng = np.random.default_rng(1)
    diffs = []
    for seed in range(5):
        for w in (fast, pb):
            w.reset(seed)
        for _ in range(8):
            # random free poses, the same for both
            while True:
                p = np.array(
                    [*rng.uniform([0.5, 0.5], [15.5, 11.5]), rng.uniform(-math.pi, math.pi)]
                )
                if min(fast._clearance(p[0], p[1])) > 0.3:  # not inside furniture or a pedestrian
                    break
            diffs.append(_compare(fast._cast(p), pb._cast(p), fast.robot.lidar_range_max))
    d = np.concatenate(diffs)
    assert np.median(d) <= 0.01
    assert (d <= 0.05).mean() >= 0.99


def test_same_commands_give_the_same_trajectories() -> None:
    """The robot's path within 1 cm, and the pedestrians' the same, in both backends. The
    pedestrians here do not see the robot: where they do, the two robots' sub-millimetre
    difference (PyBullet integrates the motion its own way) reaches them through the social
    force, and a crowd walking its loops amplifies it to metres within some 15 s."""
    sc = load_scenario("restaurant")
    base = load_sim_config()
    cfg = dataclasses.replace(
        base,
        pedestrians=dataclasses.replace(base.pedestrians, robot_scale=0.0, robot_wall_scale=0.0),
    )
    fast, pb = FastWorld(sc, cfg), PyBulletWorld(sc, cfg)
    rng = np.random.default_rng(2)
    cmds = rng.uniform([0.0, -1.5], [0.8, 1.5], size=(200, 2))
    for seed in (11, 12):
        for w in (fast, pb):
            w.reset(seed, task=0)
        for v, om in cmds:
            for w in (fast, pb):
                w.step(v, om)
            assert np.abs(fast.pose[:2] - pb.pose[:2]).max() <= 0.01
            assert np.abs(fast.peds.pos - pb.peds.pos).max() <= 1e-9
        assert fast.collisions == pb.collisions > 0
    pb.close()


def test_same_seed_same_episode_other_seed_other_pedestrians() -> None:
    sc = load_scenario("restaurant")
    cfg = load_sim_config()

    def run(seed: int) -> tuple[np.ndarray, np.ndarray]:
        w = FastWorld(sc, cfg)
        w.reset(seed)
        traj, peds = [], []
        for k in range(60):
            w.step(0.4, 0.3 * math.sin(k / 10))
            traj.append(w.pose.copy())
            peds.append(w.peds.pos.copy())
        return np.array(traj), np.array(peds)

    a, b, c = run(4), run(4), run(5)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert not np.allclose(a[1], c[1])


def test_blocked_pedestrian_draws_are_the_one_at_a_time_search_exactly() -> None:
    # Pedestrians' waypoints and crossing routes are drawn and tested in blocks, then the
    # generator is rewound; a seed must give what drawing and testing one at a time gives,
    # and leave the generator where that search leaves it.
    sc = load_scenario("home1")
    geo = sc.geometry()
    bounds = np.array(sc.bounds, dtype=np.float64)
    avoid = np.array([[2.0, 2.0], [6.0, 3.0]])
    need, keepout = 0.35, 1.0
    found = 0
    for seed in range(20):
        ref, got = np.random.default_rng(seed), np.random.default_rng(seed)
        want = []
        while len(want) < 30:
            p = ref.uniform(bounds[:2], bounds[2:])
            if geo.clearance(p[None])[0] >= need and np.hypot(*(avoid - p).T).min() >= keepout:
                want.append(p)
        pts = _free_points(got, geo, bounds, need, avoid, keepout, 30)
        assert np.array_equal(pts, np.array(want))
        assert ref.uniform() == got.uniform()

        start, goal = sample_task(sc, ref, 0.2, 0.1)
        start2, goal2 = sample_task(sc, got, 0.2, 0.1)
        assert np.array_equal(start, start2) and np.array_equal(goal, goal2)
        d = goal[:2] - start[:2]
        n = np.array([-d[1], d[0]]) / np.hypot(*d)
        want_route = None
        for _ in range(500):
            c = start[:2] + ref.uniform(0.2, 0.8) * d
            h = ref.uniform(1.0, 3.0)
            a, b = c + n * h, c - n * h
            if ref.uniform() < 0.5:
                a, b = b, a
            ends = np.array([a, b])
            inside = np.all((ends >= bounds[:2] + need) & (ends <= bounds[2:] - need))
            if inside and np.all(geo.clearance(ends) >= need):
                want_route = (a, b)
                break
        route = _crossing(got, start[:2], d, n, (1.0, 3.0), bounds, need, geo)
        found += route is not None
        assert (route is None) == (want_route is None)
        if route is not None and want_route is not None:
            assert np.array_equal(route, want_route)
        assert ref.uniform() == got.uniform()
    assert found >= 10  # most tasks of the home fit a crossing: the test saw routes


def test_in_sight_is_blocked_by_a_wall_between_and_what_it_passes_too_near() -> None:
    """A way is open unless it crosses a wall or passes a wall's end or a pillar nearer than
    the pedestrian's radius; passed wide, they leave it open."""
    sc = scenario_from_dict(
        {
            "name": "sight",
            "bounds": [0, 0, 10, 10],
            "walls": [[[5.0, 0.0], [5.0, 6.0]]],
            "cylinders": [{"center": [2.0, 8.0], "radius": 0.3}],
            "tasks": [{"start": [1.0, 1.0, 0.0], "goal": [9.0, 1.0]}],
        }
    )
    geo = sc.geometry()
    a = np.array([[1.0, 3.0], [1.0, 7.0], [1.0, 8.0], [1.0, 8.7], [6.0, 2.0], [1.0, 6.2]])
    b = np.array([[9.0, 3.0], [9.0, 7.0], [3.0, 8.0], [3.0, 8.7], [9.0, 5.0], [9.0, 6.2]])
    # through the wall; past its end; into the pillar; past it by 0.4 m (> 0.25); beside the
    # wall; past its end by 0.15 m (its outline reaches y = 6.05): too near to pass
    assert in_sight(geo, a, b, 0.25).tolist() == [False, True, False, True, True, False]
    assert in_sight(geo, a[5:], b[5:], 0.1)[0]  # a narrower pedestrian does pass there
    assert not in_sight(geo, a[3:4], b[3:4], 0.5)[0]  # a wider one does not pass the pillar


def test_random_routes_in_sight_run_every_leg_in_the_open() -> None:
    """With its loops in sight (the restaurant's ``in_sight``) every leg a pedestrian walks,
    from its start round its whole loop and back to the first waypoint, is open; with free
    points drawn independently the restaurant's walls cut some."""
    on = load_scenario("restaurant")
    assert on.pedestrians.in_sight
    off = dataclasses.replace(on, pedestrians=dataclasses.replace(on.pedestrians, in_sight=False))
    geo = on.geometry()
    blocked = {True: 0, False: 0}
    for flag, sc in ((True, on), (False, off)):
        w = FastWorld(sc, load_sim_config())
        for seed in range(6):
            w.reset(seed)
            p = w.peds
            for i in range(p.count):
                route = p.routes[i, : p.route_len[i]]
                legs_from = np.vstack([p.pos[i], route])
                legs_to = np.vstack([route, route[:1]])
                blocked[flag] += int((~in_sight(geo, legs_from, legs_to, p.radius)).sum())
        w.close()
    assert blocked[True] == 0
    assert blocked[False] > 0


def test_batched_backend_equals_single_worlds() -> None:
    sc = load_scenario("site30").with_pedestrians(10)
    cfg = load_sim_config()
    n = 3
    batch = BatchWorld(n, cfg)
    singles = [FastWorld(sc, cfg) for _ in range(n)]
    for e in range(n):
        batch.set_scenario(e, sc)
        batch.reset(e, 100 + e)
        singles[e].reset(100 + e)
    rng = np.random.default_rng(0)
    for _ in range(50):
        cmds = rng.uniform([0, -1], [0.8, 1], size=(n, 2))
        batch.step(cmds)
        for e, w in enumerate(singles):
            w.step(*cmds[e])
    scans = batch.scans()
    for e, w in enumerate(singles):
        assert np.allclose(batch.pose[e], w.pose, atol=1e-9)
        assert np.allclose(batch.pedestrians(e)[:, :2], w.peds.pos, atol=1e-9)
        assert np.array_equal(scans[e], w.scan())
        assert batch.collisions[e] == w.collisions


def test_pedestrians_blind_to_the_robot_walk_as_if_it_were_not_there() -> None:
    """An env whose pedestrians do not see the robot moves them as a world without robot
    repulsion does; the env beside it, whose pedestrians see the robot, moves them otherwise."""
    sc = load_scenario("site30").with_pedestrians(15)
    cfg = load_sim_config()
    peds_cfg = dataclasses.replace(cfg.pedestrians, robot_scale=0.0, robot_wall_scale=0.0)
    blind_world = FastWorld(sc, dataclasses.replace(cfg, pedestrians=peds_cfg))
    batch = BatchWorld(2, cfg)
    batch.ped_sees_robot[1] = False
    for e in range(2):
        batch.set_scenario(e, sc)
        batch.reset(e, 7)
    blind_world.reset(7)
    for _ in range(150):  # head for the goal: the crossing routes cut the way there
        x, y, yaw = batch.pose[0]
        turn = math.atan2(batch.goal[0, 1] - y, batch.goal[0, 0] - x) - yaw
        cmd = (0.5, 2.0 * math.atan2(math.sin(turn), math.cos(turn)))
        batch.step(np.array([cmd, cmd]))
        blind_world.step(*cmd)
    assert np.allclose(batch.pedestrians(1)[:, :2], blind_world.peds.pos, atol=1e-9)
    assert not np.allclose(batch.pedestrians(0)[:, :2], batch.pedestrians(1)[:, :2], atol=1e-3)


def test_driving_into_a_wall_is_one_collision_event_and_no_pass_through() -> None:
    sc = load_scenario("home1")
    w = FastWorld(sc, load_sim_config())
    w.reset(0, start=np.array([5.5, 1.0, 0.0]), goal=np.array([6.5, 1.0]))  # wall at x = 7
    for _ in range(80):
        w.step(0.8, 0.0)
    assert w.collisions == 1
    assert w.pose[0] < 7.0 - 0.05 - w.robot.radius + 0.1
    assert w.in_collision


def test_sim_service_lockstep_over_zenoh(zbus: ZenohBus, start_service) -> None:  # type: ignore[no-untyped-def]
    ns = "tb3"
    odom = Inbox(zbus, keys.key(ns, keys.ODOM), Odom)
    scan = Inbox(zbus, keys.key(ns, keys.SCAN), Scan)
    truth = Inbox(zbus, keys.key(ns, keys.SIM_TRUTH), SimTruth)
    start_service("sim", sets=["autostart=false", "lockstep_timeout_s=30"])  # PyBullet backend
    rep = query_one(
        zbus,
        keys.key(ns, keys.SIM_EPISODE),
        EpisodeRequest(op="reset", scenario="home1", task=0, seed=1),
        EpisodeReply,
    )
    assert rep.ok, rep.error
    cmd_key = keys.key(ns, keys.CMD_SAFE)
    last = None
    for k in range(50):
        o = odom.wait_for(lambda m, k=k: m.seq == k)
        s = scan.wait_for(lambda m, k=k: m.seq == k)
        t = truth.wait_for(lambda m, k=k: m.seq == k)
        assert (
            s.ranges.shape == (1080,)
            and math.isclose(o.x, t.x)
            and math.isclose(o.stamp, 0.1 * k, abs_tol=1e-9)
        )
        if last is not None:  # moved as commanded: forward along +x at up to 0.4 m/s
            assert 0.0 <= o.x - last.x <= 0.4 * 0.1 + 1e-9
        last = o
        from zenav.msg import encode

        zbus.put(cmd_key, encode(SafeTwist(v=0.4, w=0.0, factor=1.0, stamp=o.stamp, seq=k)))
    assert last is not None and last.x > 1.0 + 0.4 * 49 * 0.1 * 0.7
    assert t.collisions == 0
    # now drive into the wall east of the start (home1: sofa / coffee-table free line y = 3)
    rep = query_one(
        zbus,
        keys.key(ns, keys.SIM_EPISODE),
        EpisodeRequest(op="reset", scenario="home1", task=0, seed=1),
        EpisodeReply,
    )
    from zenav.msg import encode

    k = 0
    final = None
    while k < 150:
        o = odom.wait_for(lambda m, k=k: m.seq == k)
        final = truth.wait_for(lambda m, k=k: m.seq == k)
        zbus.put(cmd_key, encode(SafeTwist(v=0.8, w=0.0, factor=1.0, stamp=o.stamp, seq=k)))
        k += 1
    assert final is not None and final.collisions == 1 and final.in_collision
