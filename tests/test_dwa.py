"""The DWA baseline's way out of its local minimum: a goal straight behind an obstacle."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from zenav.config import from_dict
from zenav.errors import ConfigError
from zenav.perception.core import Perception, load_perception_config
from zenav.policy.dwa import Detour, DetourConfig
from zenav.policy.lowlevel import (
    DWAPolicy,
    LowLevelObs,
    load_lowlevel_config,
    make_motion_policy,
    subgoal_in_robot_frame,
)
from zenav.sim.world import make_world
from zenav.worlds.scenario import scenario_from_dict

PCFG = load_perception_config()
GOAL = (7.5, 5.0)
#: a 3 m wide panel across the straight line from the start to the goal, 2 m behind it
PANEL_ROOM = {
    "name": "panel",
    "bounds": [0, 0, 10, 10],
    "walls": [[[0, 0], [10, 0], [10, 10], [0, 10], [0, 0]]],
    "boxes": [{"center": [5.0, 5.0], "size": [0.6, 3.0], "yaw": 0}],
    "tasks": [{"start": [3, 5, 0.0], "goal": list(GOAL)}],
}


def drive(detour: bool, ticks: int) -> tuple[float, int, int]:
    """DWA toward GOAL in PANEL_ROOM: (distance left [m], collisions, detours taken)."""
    lcfg = load_lowlevel_config()
    dwa = dataclasses.replace(lcfg.dwa, detour=dataclasses.replace(lcfg.dwa.detour, enabled=detour))
    policy = make_motion_policy(dataclasses.replace(lcfg, policy="dwa", dwa=dwa), PCFG)
    assert isinstance(policy, DWAPolicy)
    policy.reset()
    world = make_world("fast", scenario_from_dict(PANEL_ROOM, "test"))
    world.reset(0, task=0)
    perc = Perception(PCFG)
    left = math.inf
    for _ in range(ticks):
        out = perc.process_lidar(world.scan(), world.robot)
        x, y, yaw, v, w = world.odom()
        left = math.hypot(GOAL[0] - x, GOAL[1] - y)
        if left < 0.3:
            break
        sub = subgoal_in_robot_frame((x, y, yaw), *GOAL)
        obs = LowLevelObs(out.ranges, out.pooled, out.points, v, w, sub, (x, y, yaw), world.time)
        world.step(*policy.act(obs))
    return left, world.collisions, policy.detour.count


def test_dwa_goes_round_a_panel_between_it_and_its_goal():
    # the premise: the plain DWA stands in front of the panel (40 s at 0.1 s a tick)
    left, _, _ = drive(detour=False, ticks=400)
    assert left > 2.0
    left, collisions, detours = drive(detour=True, ticks=400)
    assert left < 0.3 and collisions == 0 and detours >= 1


def lidar(walls: list[tuple[float, float, float, float]]) -> tuple[np.ndarray, np.ndarray]:
    """Ranges of a full-circle scan from the origin to axis-aligned boxes (x0, y0, x1, y1)."""
    angles = np.linspace(-math.pi, math.pi, 720, endpoint=False)
    ranges = np.full(angles.shape, np.inf)
    for t in np.linspace(0.0, 8.0, 1601):  # march along each beam
        px, py = t * np.cos(angles), t * np.sin(angles)
        for x0, y0, x1, y1 in walls:
            hit = (px >= x0) & (px <= x1) & (py >= y0) & (py <= y1) & np.isinf(ranges)
            ranges[hit] = t
    return ranges, angles


def test_detour_waits_for_the_window_goes_round_the_freer_side_and_hands_the_goal_back():
    cfg = DetourConfig(window_s=6.0, progress_m=0.3, angle=math.pi / 2, clear_m=1.5, max_s=8.0)
    det = Detour(cfg, radius=0.2)
    # a panel 0.5 m ahead reaching 0.5 m to the left and 3 m to the right: the left is freer
    ranges, angles = lidar([(0.5, -3.0, 0.8, 0.5)])
    goal = (4.0, 0.0)
    for k in range(60):  # standing still for 5.9 s: no detour yet
        assert det.goal((0.0, 0.0, 0.0), 0.1 * k, goal, ranges, angles) == goal
    x, y = det.goal((0.0, 0.0, 0.0), 6.0, goal, ranges, angles)
    assert det.side == 1.0 and det.count == 1
    assert x == pytest.approx(0.0, abs=1e-9) and y == pytest.approx(4.0)  # the goal, abeam left
    # past the panel's end, 1 m to the left (the robot at y = 1, its goal now 1 m to its right):
    # the lane toward the goal is free, the goal again
    clear, a = lidar([(0.5, -4.0, 0.8, -0.5)])
    sub = (4.0, -1.0)
    assert det.goal((0.0, 1.0, 0.0), 7.0, sub, clear, a) == sub and det.side == 0.0
    # the goal moved in the world: a fresh window, no detour however long it stands
    det.goal((0.0, 0.0, 0.0), 20.0, (0.0, 3.0), ranges, angles)
    assert det.goal((0.0, 0.0, 0.0), 25.0, (0.0, 3.0), ranges, angles) == (0.0, 3.0)


def test_detour_gives_up_after_max_s_and_progress_restarts_the_window():
    det = Detour(DetourConfig(window_s=2.0, max_s=3.0), radius=0.2)
    ranges, angles = lidar([(0.5, -3.0, 0.8, 3.0)])  # a wall ahead, never clear
    goal = (4.0, 0.0)
    det.goal((0.0, 0.0, 0.0), 0.0, goal, ranges, angles)
    assert det.goal((0.0, 0.0, 0.0), 2.0, goal, ranges, angles) != goal  # detour from 2 s
    assert det.goal((0.0, 0.0, 0.0), 4.9, goal, ranges, angles) != goal
    assert det.goal((0.0, 0.0, 0.0), 5.0, goal, ranges, angles) == goal  # 3 s: given up
    assert det.goal((0.0, 0.0, 0.0), 6.9, goal, ranges, angles) == goal  # a fresh window
    # moving toward the goal keeps the window open (the same goal in the world, 0.5 m nearer)
    det.goal((0.5, 0.0, 0.0), 6.95, (3.5, 0.0), ranges, angles)
    assert det.goal((0.5, 0.0, 0.0), 8.5, (3.5, 0.0), ranges, angles) == (3.5, 0.0)


def test_detour_reads_unknown_beams_as_no_room():
    # the same panel as above, the freer left side unknown (NaN: nearer than the lidar reads)
    ranges, angles = lidar([(0.5, -3.0, 0.8, 0.5)])
    ranges[angles > 0.3] = np.nan
    det = Detour(DetourConfig(window_s=1.0), radius=0.2)
    det.goal((0.0, 0.0, 0.0), 0.0, (4.0, 0.0), ranges, angles)
    x, y = det.goal((0.0, 0.0, 0.0), 1.0, (4.0, 0.0), ranges, angles)
    assert det.side == -1.0 and math.isfinite(x) and y == pytest.approx(-4.0)


def test_detour_config_refuses_an_angle_outside_the_half_turn():
    with pytest.raises(ConfigError, match="angle"):
        from_dict(DetourConfig, {"angle": 3.5}, "lowlevel.yaml", "dwa.detour")


def test_the_numpy_scorer_chooses_as_the_compiled_one() -> None:
    """The watchdog's DWA scores in numpy (a learned policy's process loads no numba): on
    seeded random scans, windows and goals it picks the compiled loops' command, or finds
    none where they find none."""
    from zenav.policy.dwa import score_numpy
    from zenav.policy.dwa_score import score
    from zenav.sim.robot import load_robot

    rng = np.random.default_rng(7)
    lcfg = load_lowlevel_config()
    cfg, rb = lcfg.dwa, load_robot(lcfg.robot)
    steps = round(cfg.horizon_s / cfg.predict_dt)
    found = 0
    for _ in range(60):
        pts = rng.uniform(-3.0, 3.0, (int(rng.integers(0, 400)), 2))
        pts = pts[np.hypot(pts[:, 0], pts[:, 1]) > rb.radius + 0.1]
        v0, w0 = rng.uniform(0.0, rb.v_max), rng.uniform(-rb.w_max, rb.w_max)
        vs = np.linspace(max(0.0, v0 - 0.15), min(rb.v_max, v0 + 0.15), cfg.v_samples)
        ws = np.linspace(w0 - 0.9, w0 + 0.9, cfg.w_samples)
        gx, gy = rng.uniform(-6.0, 6.0, 2)
        args = (v0, w0, rb.a_max, rb.alpha_max, pts, gx, gy, steps, cfg.predict_dt, rb.radius)
        args += (cfg.safety_margin, cfg.clearance_cap, rb.v_max, cfg.heading_weight)
        args += (cfg.goal_weight, cfg.clearance_weight, cfg.speed_weight)
        want = score(vs, ws, *args)
        assert score_numpy(vs, ws, *args) == pytest.approx(want, abs=1e-12)
        found += want[2]
    assert 10 < found < 60, "some windows have an admissible command, some none"


def test_the_progress_clock_counts_from_the_last_progress_or_the_last_new_goal() -> None:
    """The clock the detour, the watchdog and the crowd model's patience share."""
    from zenav.policy.dwa import ProgressClock

    clock = ProgressClock(progress_m=0.5, new_goal_m=0.25)
    assert clock.update((5.0, 0.0), 5.0, 0.0), "the first goal starts the count"
    assert not clock.update((5.0, 0.0), 4.7, 3.0) and clock.idle(3.0) == 3.0, "0.3 m: none"
    assert not clock.update((5.0, 0.0), 4.4, 4.0) and clock.idle(6.0) == 2.0, "0.6 m: progress"
    assert not clock.update((5.2, 0.0), 4.4, 7.0) and clock.goal == (5.0, 0.0), "within 0.25 m"
    assert clock.update((5.3, 0.0), 4.4, 8.0) and clock.idle(8.0) == 0.0, "another goal"
    clock.restart(4.4, 20.0)
    assert clock.idle(21.0) == 1.0 and clock.best == 4.4
    fixed, follow = (ProgressClock(0.5, 0.25, follow_goal=f) for f in (False, True))
    for c in (fixed, follow):
        c.update((5.0, 0.0), 5.0, 0.0)
        c.update((5.2, 0.0), 4.0, 1.0)  # progress, 0.2 m from the goal held
    assert fixed.goal == (5.0, 0.0) and follow.goal == (5.2, 0.0), "follow: the tick's goal"
    assert fixed.update((5.4, 0.0), 4.0, 2.0), "0.4 m from the first goal: another"
    assert not follow.update((5.4, 0.0), 4.0, 2.0), "0.2 m from the goal held: the same"
