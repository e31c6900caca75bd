"""Scenarios, procedural maps, robot kinematics and social-force pedestrians."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from zenav.errors import ScenarioError
from zenav.sim.motion import integrate, limit_twist
from zenav.sim.robot import load_robot
from zenav.sim.world import FastWorld, load_sim_config
from zenav.worlds.procedural import generate, load_procedural_config
from zenav.worlds.scenario import load_scenario, sample_task, scenario_from_dict, shipped

PAPER_SETS = ["office1", "office2", "home1", "home2", "restaurant", "site30"]


def test_the_paper_test_sets_are_shipped_and_valid() -> None:
    assert set(PAPER_SETS) <= set(shipped())
    for n in PAPER_SETS:
        sc = load_scenario(n)
        assert sc.tasks and len(sc.geometry().segments) >= 16
    assert load_scenario("restaurant").pedestrians.count == 23
    site = load_scenario("site30")
    assert site.bounds == (0.0, 0.0, 30.0, 30.0) and site.pedestrians.mode == "cross"
    rng = np.random.default_rng(0)
    for _ in range(20):
        s, g = sample_task(site, rng, 0.2, 0.1)
        assert np.hypot(*(g - s[:2])) > 10


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "s.yaml"
    p.write_text(text)
    return p


BASE = "name: t\nbounds: [0, 0, 10, 10]\nwalls:\n  - [[0, 0], [10, 0], [10, 10], [0, 10], [0, 0]]\n"


@pytest.mark.parametrize(
    "extra,field,reason",
    [
        ("colour: red\ntasks: []\n", "colour", "unknown key"),
        ("boxes:\n  - {center: [1, 2, 3], size: [1, 1]}\n", "boxes[0].center", "2 items"),
        ("tasks:\n  - {start: [5, 5, 0], goal: [20, 5]}\n", "tasks[0].goal", "outside bounds"),
        (
            "boxes:\n  - {center: [5, 5], size: [2, 2]}\ntasks:\n  - {start: [5, 5, 0], goal: [8, 8]}\n",
            "tasks[0].start",
            "inside an obstacle",
        ),
        (
            "tasks:\n  - {start: [0.05, 5, 0], goal: [8, 8]}\n",
            "tasks[0].start",
            "inside an obstacle",
        ),
        ("tasks:\n  - {goal: [8, 8]}\n", "tasks[0]", "exactly one of start"),
        ("pedestrians: {count: 2, mode: routes}\n", "pedestrians", "needs at least one route"),
        ("pedestrians: {count: 2, mode: sideways}\n", "pedestrians.mode", "one of"),
        (
            "pedestrians: {count: 2, mode: routes, routes: [[[1, 1]]]}\n",
            "pedestrians",
            "a route needs at least two waypoints",
        ),
        (
            "pedestrians: {count: 2, mode: cross, in_sight: true}\n",
            "pedestrians",
            "in_sight applies to mode 'random' only",
        ),
    ],
)
def test_bad_scenarios_are_refused_with_file_field_reason(
    tmp_path: Path, extra: str, field: str, reason: str
) -> None:
    p = _write(tmp_path, BASE + extra)
    with pytest.raises(ScenarioError) as e:
        load_scenario(p)
    assert e.value.source == str(p)
    assert e.value.field == field, e.value
    assert reason in e.value.reason


def test_pedestrians_say_how_they_walk(tmp_path: Path) -> None:
    assert load_scenario("restaurant").pedestrians.describe() == (
        "23 pedestrians on random loops in sight"
    )
    assert load_scenario("site30").pedestrians.describe() == (
        "15 pedestrians crossing the robot's path"
    )
    assert load_scenario("home1").pedestrians.describe() == "no pedestrians"
    p = _write(
        tmp_path, BASE + "pedestrians: {count: 2, mode: routes, routes: [[[1, 1], [3, 1]]]}\n"
    )
    assert load_scenario(p).pedestrians.describe() == "2 pedestrians on given routes"


def test_malformed_bounds_refused(tmp_path: Path) -> None:
    p = _write(tmp_path, "name: bad\nbounds: [0, 0, 5]\nwalls: []\n")
    with pytest.raises(ScenarioError, match="bounds"):
        load_scenario(p)


def test_unknown_shipped_name_lists_the_shipped_ones() -> None:
    with pytest.raises(ScenarioError, match="home2"):
        load_scenario("no_such_place")


def test_procedural_maps_are_seeded_varied_and_valid() -> None:
    cfg = load_procedural_config()
    a, b, c = generate(7, cfg), generate(7, cfg), generate(8, cfg)
    assert a == b
    assert a != c
    sizes = set()
    for seed in range(12):
        sc = generate(seed, cfg)
        sizes.add(round(sc.bounds[2], 1))
        g = sc.geometry()
        assert len(g.segments) > 4
        s, goal = sample_task(sc, np.random.default_rng(seed), 0.2, 0.1)
        assert g.clearance(np.array([s[:2], goal]))[0] >= 0.3
    assert len(sizes) > 5


def test_clearance_is_exact_for_a_wall() -> None:
    sc = scenario_from_dict(
        {"name": "w", "bounds": [0, 0, 10, 10], "walls": [[[5, 0], [5, 10]]], "wall_thickness": 0.2}
    )
    g = sc.geometry()
    d = g.clearance(np.array([[4.0, 5.0], [5.0, 5.0], [7.0, 5.0]]))
    assert np.allclose(d, [0.9, 0.0, 1.9])


def test_kinematics_limits_and_exact_arcs() -> None:
    rb = load_robot("sim")
    v, w = limit_twist(rb, 0.0, 0.0, 5.0, -9.0, 0.1)
    assert math.isclose(v, rb.a_max * 0.1) and math.isclose(w, -rb.alpha_max * 0.1)
    v, w = 0.5, 2 * math.pi / 10.0  # one turn in 10 s = 100 steps of 0.1 s
    x, y, yaw = 0.0, 0.0, 0.0
    ys = []
    for _ in range(100):
        x, y, yaw = integrate(x, y, yaw, v, w, 0.1)
        ys.append(y)
    assert abs(x) < 1e-9 and abs(y) < 1e-9  # a full circle closes exactly
    assert math.isclose(max(ys), 2 * v / w, rel_tol=1e-3)  # diameter 2 v / w
    tb3 = load_robot("turtlebot3_burger")
    assert (tb3.v_max, tb3.w_max) == (0.22, 2.84)


def _open_world(peds: dict, size: float = 20.0) -> FastWorld:
    sc = scenario_from_dict(
        {
            "name": "open",
            "bounds": [0, 0, size, size],
            "walls": [[[0, 0], [size, 0], [size, size], [0, size], [0, 0]]],
            "pedestrians": peds,
            "tasks": [{"start": [1.0, 1.0, 0.0], "goal": [1.5, 1.0]}],
        }
    )
    return FastWorld(sc, load_sim_config())


def test_lone_pedestrian_reaches_its_goal_at_its_desired_speed() -> None:
    w = _open_world({"count": 1, "speed": 1.0, "mode": "routes", "routes": [[[3, 10], [17, 10]]]})
    w.reset(0, task=0)
    w.peds.pos[0] = (3.0, 10.0)
    speeds, reached = [], None
    for k in range(300):
        w.step(0.0, 0.0)
        speeds.append(float(np.hypot(*w.peds.vel[0])))
        if reached is None and np.hypot(*(w.peds.pos[0] - (17.0, 10.0))) < 0.5:
            reached = k
    assert reached is not None
    cruise = np.array(speeds[30 : reached - 5])
    assert abs(np.median(cruise) - 1.0) < 0.05


def test_two_head_on_pedestrians_pass_without_overlap() -> None:
    w = _open_world(
        {
            "count": 2,
            "speed": 1.0,
            "mode": "routes",
            "routes": [[[3, 10], [17, 10]], [[17, 10.05], [3, 10.05]]],
        }
    )
    w.reset(0, task=0)
    w.peds.pos[:] = [(3.0, 10.0), (17.0, 10.05)]
    w.peds.route_idx[:] = 0
    gap, x0, x1 = [], [], []
    for _ in range(150):
        w.step(0.0, 0.0)
        gap.append(float(np.hypot(*(w.peds.pos[0] - w.peds.pos[1]))))
        x0.append(w.peds.pos[0, 0])
        x1.append(w.peds.pos[1, 0])
    assert min(gap) >= 2 * w.peds.radius
    assert max(x0) > 16 and min(x1) < 4  # both got past each other to their goals


def test_no_pedestrian_walks_through_a_wall() -> None:
    sc = load_scenario("restaurant")
    w = FastWorld(sc.with_pedestrians(23, 1.2), load_sim_config())
    w.reset(5)
    g = sc.geometry()
    worst = np.inf
    for _ in range(400):
        w.step(0.0, 0.0)
        worst = min(worst, float(g.clearance(w.peds.pos).min()))
        assert not g.inside_solid(w.peds.pos).any()
        assert (w.peds.pos >= 0).all() and (w.peds.pos <= 16).all()
    assert worst > 0.5 * w.peds.radius


def test_generated_scenarios_by_name(tmp_path: Path) -> None:
    """GENERATOR:SEED is that generator config's map of that seed; an evaluation's episode i
    runs on the map i seeds after it; bad names are refused with the reason."""
    from zenav.worlds.scenario import episode_scenario

    sc = load_scenario("procedural:3000000")
    ref = generate(3000000, load_procedural_config(), load_robot("sim").radius)
    assert sc.name == "procedural:3000000"
    assert sc.walls == ref.walls and sc.boxes == ref.boxes and sc.bounds == ref.bounds
    large = load_scenario("procedural_large:3000000")
    assert large.bounds != sc.bounds  # the generator config is part of the name
    assert episode_scenario("procedural:3000000", 7) == "procedural:3000007"
    assert episode_scenario("home2", 7) == "home2"
    with pytest.raises(ScenarioError, match="no generator config 'nosuch'"):
        load_scenario("nosuch:5")
    with pytest.raises(ScenarioError, match="GENERATOR:SEED"):
        load_scenario("procedural:five")
    odd = tmp_path / "my:5.yaml"  # a file whose name has a colon is still a file
    odd.write_text((Path(__file__).parents[1] / "config/scenarios/home1.yaml").read_text())
    assert episode_scenario(str(odd), 3) == str(odd) and load_scenario(str(odd)).name == "home1"
