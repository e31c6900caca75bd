"""Safety filter core on hand-built scans (robot at the origin facing +x unless stated)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scans import circle_ranges

from zenav.config import ConfigError
from zenav.perception.core import adapt_scan, load_perception_config
from zenav.safety.core import (
    Evade,
    SafetyConfig,
    SafetyFilter,
    Slide,
    Zone,
    arc_points,
    contact_intervals,
    fit_circles,
    guarding,
    load_safety_config,
)
from zenav.sim.robot import load_robot

N = 1080
ANG = -math.pi + np.arange(N) * 2 * math.pi / N
#: The speed scaler alone (stages 1-5, 8): the hand-computed zone cases.
CFG = SafetyConfig(evade=Evade(enabled=False), slide=Slide(enabled=False))
#: As shipped: with the evade stage.
SHIPPED = SafetyConfig()


def scan_with(
    circles: list[tuple[float, float, float]] = (),
    wall_x: float | None = None,
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> np.ndarray:
    """Ranges from ``pose`` to circles (x, y, r) and an infinite wall x = wall_x (odom frame)."""
    return circle_ranges(ANG, list(circles), pose, wall_x)


def run(
    f: SafetyFilter,
    frames: list[tuple[float, list, float | None]],
    v: float,
    w: float,
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
):  # type: ignore[no-untyped-def]
    """Feed scans (stamp, circles, wall) and filter (v, w) after the last one."""
    verdict = None
    for stamp, circles, wall in frames:
        verdict = f.step(v, w, stamp, scan_with(circles, wall, pose), ANG, pose, stamp, stamp)
    return verdict


def test_clear_path_passes_unchanged() -> None:
    f = SafetyFilter(CFG)
    v = run(f, [(0.0, [(0.0, 4.0, 0.3)], None)], 0.8, 0.1)
    assert (v.v, v.w, v.factor, v.kind) == (0.8, 0.1, 1.0, "")
    assert f.interventions == 0


def test_head_on_pedestrian_stops_the_robot_before_contact() -> None:
    # a pedestrian 2.0 m ahead walking at 1.2 m/s toward the robot; robot commands 0.8 m/s.
    # closing speed 2.0 m/s, contact distance r + r_p + margin = 0.6 m -> ttc = 0.7 s at full speed
    f = SafetyFilter(CFG)
    frames = [(0.1 * k, [(2.0 + 1.2 * 0.1 * (4 - k), 0.0, 0.25)], None) for k in range(5)]
    v = run(f, frames, 0.8, 0.0)
    assert v.kind in ("slowdown", "approach", "stop") and v.factor < 0.5
    assert 0.5 < v.ttc < 0.9  # hand value 0.7 s within the tracker's velocity estimate
    # a moment later (pedestrian 1.2 m ahead, still closing): stop
    frames = [(0.5 + 0.1 * k, [(1.2 + 1.2 * 0.1 * (4 - k), 0.0, 0.25)], None) for k in range(5)]
    v = run(f, frames, 0.8, 0.0)
    assert v.factor == 0.0 and v.v == 0.0 and v.kind == "stop"


def test_crossing_pedestrian_slows_the_robot() -> None:
    # a pedestrian crossing 1.6 m ahead from the right at 1.0 m/s, now 1.2 m to the side: at full
    # speed the robot meets it about 1.35 s from now; at half speed it passes in front
    f = SafetyFilter(CFG)
    frames = [(0.1 * k, [(1.6, -1.2 - 0.1 * (4 - k), 0.25)], None) for k in range(5)]
    v = run(f, frames, 0.8, 0.0)
    # the track's velocity is still settling after five scans: the contact comes near 1.35 s
    assert 0.0 < v.factor < 1.0 and v.v < 0.8 and 0.8 < v.ttc < 1.7


def test_wall_ahead_at_speed_stops() -> None:
    # wall 0.45 m ahead at 0.8 m/s: contact (radius + margin 0.25 m) in 0.25 s < stop 0.4 s
    f = SafetyFilter(CFG)
    v = run(f, [(0.0, [], 0.45)], 0.8, 0.0)
    assert v.kind == "stop" and v.v == 0.0
    assert math.isclose(v.ttc, 0.3, abs_tol=0.05)  # first rollout step past contact


def test_wall_farther_ahead_approach_slows_smoothly() -> None:
    f = SafetyFilter(CFG)
    v = run(f, [(0.0, [], 1.6)], 0.8, 0.0)
    # contact after (1.6 - 0.25) m; keeping ttc >= 1.5 s allows <= 0.9 m/s: no change at 0.8
    assert v.factor == 1.0
    v = run(f, [(0.1, [], 1.0)], 0.8, 0.0)
    assert 0.0 < v.factor < 1.0 and v.v * 1.5 <= 1.0 - 0.25 + 0.1


def test_stale_odom_stops_with_the_reason() -> None:
    f = SafetyFilter(CFG)
    r = scan_with([], None)
    v = f.step(0.5, 0.0, 10.0, r, ANG, (0.0, 0.0, 0.0), 10.0, 9.0)
    assert v.kind == "stale" and (v.v, v.w) == (0.0, 0.0) and "odom" in v.reason
    assert f.interventions == 1


def test_robot_next_to_a_wall_can_turn_and_drive_away() -> None:
    f = SafetyFilter(CFG)
    frames = [(0.0, [], 0.24)]  # wall 0.24 m ahead: already inside the margin
    back = run(f, frames, -0.2, 0.0)
    assert back.factor == 1.0 and back.v == -0.2  # backing off increases clearance: untouched
    turn = run(f, [(0.1, [], 0.24)], 0.0, 1.5)
    assert turn.w == 1.5  # turning in place is always possible
    fwd = run(f, [(0.2, [], 0.24)], 0.5, 1.0)
    assert fwd.v == 0.0 and fwd.w == 1.0  # forward is stopped, the turn is kept


@pytest.mark.parametrize("gap", [0.21, 0.23])
def test_a_robot_deep_in_the_margin_can_still_back_away(gap: float) -> None:
    """Nearer a wall than one rollout step gets it out of the margin (0.25 m), every rollout
    is in contact at its first step; backing off still never comes closer, so it passes, as
    does holding still. Driving on along the wall passes too (it never comes closer), and
    turning toward it is stopped."""
    f = SafetyFilter(CFG)
    back = run(f, [(0.0, [], gap)], -0.2, 0.0)
    assert (back.v, back.w, back.factor, back.kind) == (-0.2, 0.0, 1.0, "")
    still = run(f, [(0.1, [], gap)], 0.0, 0.0)
    assert (still.v, still.w, still.kind) == (0.0, 0.0, "")
    along = run(f, [(0.2, [], gap)], 0.3, 0.0, pose=(0.0, 0.0, math.pi / 2))
    assert (along.v, along.kind) == (0.3, "")
    toward = run(f, [(0.3, [], gap)], 0.3, -1.0, pose=(0.0, 0.0, math.pi / 2))
    assert toward.v == 0.0 and toward.kind == "stop"


def test_a_robot_inside_a_pedestrians_margin_steps_away() -> None:
    """A tracked walker 0.5 m off, standing (contact with the margin: 0.6 m): every rollout
    touches at once, so the zones read nothing; the evade stage backs the robot off, and a
    command that backs off already passes unchanged."""
    f = SafetyFilter(SHIPPED)
    moving = np.array([[0.5, 0.0, 0.0, 0.0]])
    away = f.filter(-0.2, 0.0, (0.0, 0.0, 0.0), np.zeros((0, 2)), moving)
    assert (away.v, away.w, away.kind) == (-0.2, 0.0, "")
    for v in (0.3, 0.0):
        at = f.filter(v, 0.0, (0.0, 0.0, 0.0), np.zeros((0, 2)), moving)
        assert at.kind == "evade" and at.v < 0.0


def test_commands_are_held_to_the_guarded_robots_limits() -> None:
    """Guarding the TurtleBot3 Burger (``guarding``): a command beyond its limits is rolled
    out, and passed, as its driver will drive it (curvature kept); its own footprint, and its
    lidar's returns from 0.12 m on, which the policies' geometry would read at 0.3 m."""
    burger = load_robot("turtlebot3_burger")
    cfg, pcfg = guarding(CFG, load_perception_config(), burger)
    assert (cfg.robot, cfg.radius, pcfg.range_min) == ("turtlebot3_burger", 0.105, 0.12)
    f = SafetyFilter(cfg)
    open_v = f.filter(0.8, 1.0, (0.0, 0.0, 0.0), np.zeros((0, 2)), np.zeros((0, 4)))
    assert (open_v.v, open_v.w) == pytest.approx((burger.v_max, 0.275)) and open_v.kind == ""
    same = SafetyFilter(CFG).filter(0.5, 1.0, (0.0, 0.0, 0.0), np.zeros((0, 2)), np.zeros((0, 4)))
    assert (same.v, same.w) == (0.5, 1.0)  # within the sim robot's limits: untouched
    src = np.full(360, np.inf, np.float32)
    src[0] = 0.14  # dead ahead of a 360-beam lidar starting at 0 rad
    r, _ = adapt_scan(src, 0.0, 2 * math.pi / 360, burger.lidar_range_min, 3.5, pcfg)
    assert float(np.nanmin(r)) == pytest.approx(0.14)  # inside the Burger's 0.155 m margin
    wall = np.array([[0.14, y] for y in np.linspace(-0.5, 0.5, 41)])
    back = f.filter(-0.1, 0.0, (0.0, 0.0, 0.0), wall, np.zeros((0, 4)))
    assert (back.v, back.kind) == (-0.1, "")  # backing off such a wall is never refused
    on = f.filter(0.1, 0.0, (0.0, 0.0, 0.0), wall, np.zeros((0, 4)))
    assert on.v == 0.0 and on.kind == "stop"


def test_zone_order_most_restrictive_wins() -> None:
    cfg = dataclasses.replace(CFG, zones=[Zone("approach", 0.5), Zone("slowdown", 3.0, 0.3)])
    f = SafetyFilter(cfg)
    v = run(f, [(0.0, [], 1.5)], 0.8, 0.0)  # contact in (1.5 - 0.25) / 0.8 = 1.56 s
    assert v.kind == "slowdown" and math.isclose(v.factor, 0.3)


def test_tracker_estimates_velocity() -> None:
    f = SafetyFilter(CFG)
    for k in range(8):
        f.observe(scan_with([(3.0 - 0.1 * k, 1.0, 0.25)]), ANG, (0.0, 0.0, 0.0), 0.1 * k)
    t = f.tracker.tracks
    moving = t[np.hypot(t[:, 2], t[:, 3]) > 0.2]
    assert (
        len(moving) == 1
        and math.isclose(moving[0, 2], -1.0, abs_tol=0.25)
        and abs(moving[0, 3]) < 0.2
    )


def test_no_sitting_duck_when_stopping_would_not_help() -> None:
    # a pedestrian coming from behind-left straight at where the robot stands; the robot's own
    # command (forward) leaves its path, stopping would be hit at the same time or earlier
    f = SafetyFilter(CFG)
    frames = [(0.1 * k, [(-1.6 + 0.12 * k, 0.0, 0.25)], None) for k in range(6)]
    v = run(f, frames, 0.6, 0.0)
    assert v.factor > 0.0  # keeps moving away instead of waiting to be hit


def test_time_running_backwards_starts_afresh() -> None:
    f = SafetyFilter(CFG)
    frames = [(10.0 + 0.1 * k, [(2.0 - 0.1 * k, 0.0, 0.25)], None) for k in range(5)]
    run(f, frames, 0.8, 0.0)
    assert len(f.tracker.tracks) and f.interventions > 0
    v = run(f, [(0.0, [], None)], 0.8, 0.0)  # a new episode: the old pedestrian is gone
    assert v.factor == 1.0 and f.interventions == 0 and len(f.tracker.tracks) == 0


def _rollout_by_definition(
    pose: tuple[float, float, float],
    v: float,
    w: float,
    pts: np.ndarray,
    movers: np.ndarray,
    clear0: float,
) -> tuple[float, bool]:
    """Step the exact unicycle and test every point and mover at every step (no pruning)."""
    x, y, th = pose
    closer = False
    r_s, r_m = (
        CFG.radius + CFG.static_margin,
        CFG.radius + CFG.pedestrian_radius + CFG.moving_margin,
    )
    for k in range(1, round(CFG.horizon_s / CFG.dt_s) + 1):
        if abs(w) > 1e-12:
            x += v / w * (math.sin(th + w * CFG.dt_s) - math.sin(th))
            y -= v / w * (math.cos(th + w * CFG.dt_s) - math.cos(th))
        else:
            x += v * math.cos(th) * CFG.dt_s
            y += v * math.sin(th) * CFG.dt_s
        th += w * CFG.dt_s
        t = k * CFG.dt_s
        d = [math.hypot(px - x, py - y) - r_s for px, py in pts]
        d += [math.hypot(m[0] + m[2] * t - x, m[1] + m[3] * t - y) - r_m for m in movers]
        if d and min(d) < 0:
            return t, True
        closer |= bool(d) and min(d) < clear0 - CFG.trap_epsilon
    return math.inf, closer


def random_scene(
    rng: np.random.Generator, extent: float, max_pts: int, movers: int, speed: float
) -> tuple[np.ndarray, np.ndarray, tuple[float, float, float]]:
    """Static returns (up to ``max_pts``) and ``movers`` tracked objects (x, y, vx, vy) within
    +-``extent`` m of a robot at the origin, facing anywhere."""
    pts = rng.uniform(-extent, extent, (int(rng.integers(0, max_pts)), 2))
    objs = np.hstack(
        [rng.uniform(-extent, extent, (movers, 2)), rng.uniform(-speed, speed, (movers, 2))]
    )
    return pts, objs, (0.0, 0.0, float(rng.uniform(-math.pi, math.pi)))


def random_command(rng: np.random.Generator) -> tuple[float, float]:
    """A command (v [m/s], w [rad/s]) forward at up to 1.2 m/s, turning at up to 1.5 rad/s."""
    return float(rng.uniform(0, 1.2)), float(rng.uniform(-1.5, 1.5))


def test_rollout_equals_its_definition() -> None:
    """The rollout's contacts, read from the static returns' solved intervals, give the same
    time to contact and the same closer-than-now flag as stepping the unicycle and testing
    every return at every step."""
    rng = np.random.default_rng(0)
    f = SafetyFilter(CFG)
    hits = 0
    for _ in range(300):
        pts, movers, pose = random_scene(rng, 4.0, 200, 3, 1.2)
        v, w = random_command(rng)
        clear0 = f.clearance(pose, pts, movers)
        got = f.ttc(pose, v, w, pts, movers, clear0)
        want = _rollout_by_definition(pose, v, w, pts, movers, clear0)
        assert math.isclose(got[0], want[0]) or got[0] == want[0] == math.inf
        assert got[1] == want[1]
        hits += math.isfinite(want[0])
    assert 30 < hits < 270  # both contact and clear rollouts were tested


def test_batched_rollouts_near_walls_equal_their_definition() -> None:
    """The batched rollouts over a grid of speed scales, away from the origin and among dense
    wall-like returns, give each scale's time to contact as testing every return at every step
    does."""
    rng = np.random.default_rng(1)
    f = SafetyFilter(CFG)
    scales = np.linspace(1.0, 0.0, 9)
    hits = 0
    for _ in range(60):
        x0, y0 = rng.uniform(-50, 50, 2)
        off = np.array([x0, y0])
        ends = rng.uniform(-3, 3, (4, 2, 2))  # four walls, 150 returns each
        t = np.linspace(0, 1, 150)[:, None]
        pts = np.vstack([e[0] + t * (e[1] - e[0]) for e in ends]) + off
        movers = np.hstack([rng.uniform(-3, 3, (2, 2)) + off, rng.uniform(-1, 1, (2, 2))])
        pose = (float(x0), float(y0), float(rng.uniform(-math.pi, math.pi)))
        v, w = float(rng.uniform(0.2, 1.2)), float(rng.uniform(-1.5, 1.5))
        got = f.ttcs(pose, v, w, scales, pts, movers)
        for s, g in zip(scales, got, strict=True):
            want = _rollout_by_definition(pose, s * v, s * w, pts, movers, math.inf)[0]
            assert math.isclose(g, want) or g == want == math.inf, (s, g, want)
            hits += math.isfinite(want)
    assert 50 < hits < 500


def test_clusters_are_runs_of_close_returns() -> None:
    """Two small objects and a wall: two objects, each a radius behind its nearest return on the
    bearing of its returns' centroid; a lone beam and the wide wall are none."""
    r = np.full(N, np.inf)
    r[100:110] = 2.0  # a small object 2 m away (10 beams ~ 0.1 m wide)
    r[300:320] = 3.0
    r[321] = 1.0  # one beam: below min_cluster_points
    r[500:900] = 4.0  # a wall: far wider than max_object_width
    f = SafetyFilter(dataclasses.replace(CFG, centre_fit_iters=0))  # the fit's starting point
    f.observe(r, ANG, (0.0, 0.0, 0.0), 0.0)
    tr = f.tracker.tracks
    assert len(tr) == 2
    for sl, rng_m in ((slice(100, 110), 2.0), (slice(300, 320), 3.0)):
        a = ANG[sl]
        bearing = math.atan2(np.sin(a).mean(), np.cos(a).mean())
        d = rng_m + CFG.pedestrian_radius
        c = (d * math.cos(bearing), d * math.sin(bearing))
        assert np.min(np.hypot(tr[:, 0] - c[0], tr[:, 1] - c[1])) < 1e-9


@pytest.mark.parametrize("occluder", [(1.0, 0.12, 0.1), (1.0, -0.1, 0.08)])
def test_a_partly_hidden_pedestrians_centre_is_fitted(occluder: tuple[float, float, float]) -> None:
    """A pedestrian 2 m ahead, half of its near side hidden behind a post 1 m away: the
    visible arc's centroid lies off the centre's bearing, and a radius behind the nearest
    return on it misses the centre by about 0.1 m; the circle fitted to the arc finds it."""
    assert CFG.centre_fit_iters > 0
    r = scan_with([(2.0, 0.0, 0.25), occluder])
    miss = {}
    for iters in (0, CFG.centre_fit_iters):
        f = SafetyFilter(dataclasses.replace(CFG, centre_fit_iters=iters))
        f.observe(r, ANG, (0.0, 0.0, 0.0), 0.0)
        tr = f.tracker.tracks
        assert len(tr) == 2  # the pedestrian and the post
        miss[iters] = float(np.min(np.hypot(tr[:, 0] - 2.0, tr[:, 1])))
    assert miss[0] > 0.05
    assert miss[CFG.centre_fit_iters] < 1e-3


def test_circle_fit_recovers_centres_from_noisy_arcs_and_leaves_a_lone_point() -> None:
    """Arcs of 40-120 degrees of circles of radius 0.25 with 1 cm of noise, fitted from 0.15 m
    off: within 2 cm. A cluster of one point cannot fix a centre: it stays where it started."""
    rng = np.random.default_rng(0)
    k = 50
    centres = rng.uniform(-3.0, 3.0, (k, 2))
    pts = []
    for c in centres:
        mid, span = rng.uniform(-math.pi, math.pi), math.radians(rng.uniform(40.0, 120.0))
        a = mid + np.linspace(-span / 2, span / 2, 25)
        arc = c + 0.25 * np.c_[np.cos(a), np.sin(a)] + rng.normal(0.0, 0.01, (25, 2))
        pts.append(arc)
    pts.append(np.array([[9.0, 9.0]]))
    start = np.vstack([centres + rng.normal(0.0, 0.15 / math.sqrt(2), (k, 2)), [[9.5, 9.0]]])
    fitted = fit_circles(np.vstack(pts), np.array([25] * k + [1]), start, 0.25, 3)
    err = np.hypot(*(fitted[:k] - centres).T)
    assert err.max() < 0.02, err.max()
    assert np.array_equal(fitted[k], start[k])


def _gauss_newton_by_definition(
    pts: np.ndarray, start: np.ndarray, radius: float, iters: int
) -> np.ndarray:
    """One cluster's circle fit in the plain form: residuals |c - p| - radius, their
    Jacobian's normal equations solved in real arithmetic, steps held to ``radius``."""
    c = start.astype(np.float64).copy()
    for _ in range(iters):
        d = c - pts
        n = np.hypot(d[:, 0], d[:, 1])
        j = d / n[:, None]
        h, g = j.T @ j, j.T @ (n - radius)
        step = -np.linalg.solve(h, g)
        c += step * min(1.0, radius / np.hypot(*step))
    return c


def test_circle_fit_equals_gauss_newton_by_definition() -> None:
    """The batched fit (two complex sums a cluster a step) takes each cluster the steps of the
    plain Gauss-Newton fit, from starts near and far (the step limit at work)."""
    rng = np.random.default_rng(1)
    pts, counts, starts, want = [], [], [], []
    for _ in range(30):
        c = rng.uniform(-4.0, 4.0, 2)
        n = int(rng.integers(3, 40))
        a = rng.uniform(-math.pi, math.pi) + np.linspace(0.0, rng.uniform(0.5, 2.5), n)
        arc = c + 0.25 * np.c_[np.cos(a), np.sin(a)] + rng.normal(0.0, 0.01, (n, 2))
        start = c + rng.normal(0.0, rng.choice([0.05, 0.6]), 2)
        pts.append(arc)
        counts.append(n)
        starts.append(start)
        want.append(_gauss_newton_by_definition(arc, start, 0.25, 3))
    got = fit_circles(np.vstack(pts), np.array(counts), np.array(starts), 0.25, 3)
    np.testing.assert_allclose(got, np.array(want), rtol=0.0, atol=1e-9)


@pytest.mark.parametrize("pose", [(0.0, 0.0, 0.0), (1.0, -2.0, 2.5)])
def test_tracks_sit_at_the_pedestrians_centre(pose: tuple[float, float, float]) -> None:
    """The scan sees a pedestrian's near side only; the track is at its centre (the centroid of
    the returns would lie about 0.2 m nearer the robot)."""
    f = SafetyFilter(CFG)
    for cx, cy in ((3.0, 1.0), (pose[0] - 1.5, pose[1] + 0.5)):
        f.reset()
        f.observe(scan_with([(cx, cy, 0.25)], pose=pose), ANG, pose, 0.0)
        (x, y, _, _), *_ = f.tracker.tracks
        assert math.hypot(x - cx, y - cy) < 0.02


def test_association_matches_as_many_tracks_as_the_gate_allows(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """Two tracks, two clusters: pairing each track with a cluster within the gate (0.6 + 0.55 m)
    beats the single nearest pair (0.4 m) that would leave a track and a cluster unmatched."""
    import zenav.safety.core as core

    tr = core.Tracker(CFG)
    tr.tracks = np.array([[0.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]])
    tr.seen = np.zeros(2)
    tr.origin = tr.tracks[:, :2].copy()
    tr.moved_at = np.full(2, -math.inf)
    tr.stamp = 0.0
    cents = np.array([[0.6, 0.0], [1.55, 0.0]])
    monkeypatch.setattr(core, "_clusters", lambda *a: (cents, np.zeros(2, bool)))
    # gate 0.5 + 2.0 * 0.1 = 0.7 m
    out = tr.update(core.scan_returns(np.full(N, np.inf), ANG, (0.0, 0.0, 0.0)), 0.1, (0.0, 0.0))
    assert len(out) == 2  # no track dropped, no new track started
    # each moved alpha of the way to its own cluster
    np.testing.assert_allclose(out[:, 0], [0.6 * CFG.alpha, 1.0 + 0.55 * CFG.alpha])


def test_prepare_then_decide_is_step() -> None:
    """The service takes each scan as it arrives (prepare) and filters the command later
    (decide): on fresh inputs that is the same verdict, tick by tick, as one step call; stale
    inputs still stop; time running backwards starts afresh in both."""
    a, b = SafetyFilter(CFG), SafetyFilter(CFG)
    stamps = [0.1 * k for k in range(12)] + [0.1 * k for k in range(6)]  # then a new episode
    cmds = [(0.8, 0.0), (0.6, 0.3), (0.3, -0.4)]
    for k, t in enumerate(stamps):
        r = scan_with([(2.5 - 1.0 * t, 0.2, 0.25), (1.5, -1.0 + 0.8 * t, 0.25)], 3.0)
        v, w = cmds[k % 3]
        want = a.step(v, w, t, r, ANG, (0.0, 0.0, 0.0), t, t)
        got = b.decide(v, w, t, (0.0, 0.0, 0.0), b.prepare(r, ANG, (0.0, 0.0, 0.0), t), t, t)
        assert got == want, k
    assert a.interventions == b.interventions > 0
    stale = b.decide(
        0.5, 0.0, 1.0, (0.0, 0.0, 0.0), b.prepare(r, ANG, (0.0, 0.0, 0.0), 0.6), 0.6, 1.0
    )
    assert stale.kind == "stale" and stale.v == 0.0 and "scan" in stale.reason


@pytest.mark.parametrize("w", [0.0, 1e-7, 1e-3, 0.7, -1.5, 6.0])
@pytest.mark.parametrize("v", [0.8, -0.5])
def test_contact_intervals_hold_exactly_the_touching_times(v: float, w: float) -> None:
    """Densely sampled along the arc (straight, nearly straight, turning either way, lapping
    its circle more than once), a time lies in one of the solved intervals exactly when some
    point is within the radius of the robot's centre then."""
    rng = np.random.default_rng(int(1000 * abs(w)) + (v > 0))
    pose = (3.0, -2.0, 0.4)
    horizon = 2.0
    u = np.linspace(0.0, horizon, 4001)[1:]
    xs, ys = arc_points(*pose, v, w, u)
    touched = 0
    for _ in range(40):
        pts = np.array(pose[:2]) + rng.uniform(-2.0, 2.0, (int(rng.integers(1, 30)), 2))
        radius = float(rng.uniform(0.1, 0.6))
        lo, hi = contact_intervals(pose, v, w, pts, radius, horizon)
        d2 = ((xs[:, None] - pts[:, 0]) ** 2 + (ys[:, None] - pts[:, 1]) ** 2).min(axis=1)
        want = d2 < radius * radius
        got = ((u[:, None] > lo) & (u[:, None] < hi)).any(axis=1)
        near_edge = np.abs(np.sqrt(d2) - radius) < 1e-9
        assert np.array_equal(got[~near_edge], want[~near_edge])
        touched += int(want.any())
    assert 5 < touched < 40  # arcs that touch and arcs that do not


def test_arc_points_are_the_exact_unicycle() -> None:
    """The arc at time t is where stepping the exact unicycle lands, also as w goes to 0."""
    for v, w in ((0.7, 1.1), (0.7, 1e-12), (-0.4, -2.0)):
        x, y = arc_points(1.0, 2.0, 0.3, v, w, np.array([0.5, 1.0]))
        t, th = 1.0, 0.3
        if abs(w) > 1e-9:
            want = (
                1.0 + v / w * (math.sin(th + w * t) - math.sin(th)),
                2.0 - v / w * (math.cos(th + w * t) - math.cos(th)),
            )
        else:
            want = (1.0 + v * t * math.cos(th), 2.0 + v * t * math.sin(th))
        assert math.isclose(x[1], want[0], abs_tol=1e-12)
        assert math.isclose(y[1], want[1], abs_tol=1e-12)


def _stand_in_the_way(cfg: SafetyConfig, ped_y: float = 0.0) -> tuple[float, int, set[str]]:
    """A robot at rest, its policy asking to stay put, and a pedestrian walking at 1.2 m/s
    from 4 m ahead straight through where it stands (offset ``ped_y``), for 5 s, the robot
    moved within its limits as the simulator moves it: (the least centre distance [m], the
    filter's interventions, the verdicts' kinds)."""
    from zenav.sim.kernels import integrate
    from zenav.sim.motion import limit_twist

    f = SafetyFilter(cfg)
    rb = f.robot
    pose, twist = (0.0, 0.0, 0.0), (0.0, 0.0)
    ped = np.array([4.0, ped_y])
    least, kinds = math.inf, set()
    for k in range(50):
        t = 0.1 * k
        verdict = f.step(0.0, 0.0, t, scan_with([(*ped, 0.25)], pose=pose), ANG, pose, t, t, twist)
        kinds.add(verdict.kind)
        twist = limit_twist(rb, *twist, verdict.v, verdict.w, 0.1)
        pose = integrate(*pose, *twist, 0.1)
        ped = ped + np.array([-0.12, 0.0])
        least = min(least, math.hypot(ped[0] - pose[0], ped[1] - pose[1]))
    return least, f.interventions, kinds


@pytest.mark.parametrize("ped_y", [0.0, 0.2, -0.3])
def test_a_still_robot_gets_out_of_the_way_of_a_pedestrian(ped_y: float) -> None:
    """A filter that only scales commands leaves a still robot to be walked into (contact at
    0.45 m between centres); the evade stage moves it out of the pedestrian's way in time."""
    contact = CFG.radius + CFG.pedestrian_radius
    least, n, kinds = _stand_in_the_way(CFG, ped_y)
    assert least < contact and n == 0 and kinds == {""}
    least, n, kinds = _stand_in_the_way(SHIPPED, ped_y)
    assert least > contact and n > 0 and "evade" in kinds


def test_a_track_moves_only_when_its_returns_moved_into_free_space() -> None:
    """A round table passed by a driving robot seems to move (its track, a pedestrian's radius
    behind the nearest return, slides round its centre as the bearing turns) but never moved
    into free space, so it is no moving track; a pedestrian walking across free space is,
    once the scan ``movers.lag`` ticks back can tell."""

    def drive_past(cfg: SafetyConfig) -> int:
        f = SafetyFilter(cfg)
        seen = 0
        for k in range(25):  # the robot drives past a 0.5 m table at 0.8 m/s
            pose = (0.08 * k, 0.0, 0.0)
            table = scan_with([(1.0, 0.9, 0.5)], pose=pose)
            seen += len(f.observe(table, ANG, pose, 0.1 * k)[1])
        return seen

    assert drive_past(dataclasses.replace(SHIPPED, free_space_test=False)) > 0
    assert drive_past(SHIPPED) == 0
    f = SafetyFilter(SHIPPED)
    pose = (0.0, 0.0, 0.0)
    for k in range(8):  # a pedestrian crosses 2 m ahead at 1 m/s
        _, moving = f.observe(scan_with([(2.0, -1.0 + 0.1 * k, 0.25)]), ANG, pose, 0.1 * k)
    assert len(moving) == 1 and np.hypot(*moving[0, 2:]) > 0.5


def test_evade_rollouts_step_as_the_simulator_moves_the_robot() -> None:
    """The evade stage's rollouts equal stepping the robot's limits and exact unicycle."""
    from zenav.sim.kernels import integrate
    from zenav.sim.motion import limit_twist

    f = SafetyFilter(SHIPPED)
    rng = np.random.default_rng(0)
    cands = np.column_stack([rng.uniform(-0.5, 1.0, 12), rng.uniform(-3.0, 3.0, 12)])
    for pose, twist in (((0.0, 0.0, 0.0), (0.0, 0.0)), ((1.0, -2.0, 2.0), (0.6, -1.5))):
        xs, ys = f._ramp(pose, twist, cands)
        for c, (cv, cw) in enumerate(cands):
            p, tw = pose, twist
            for k in range(xs.shape[1]):
                tw = limit_twist(f.robot, *tw, cv, cw, CFG.dt_s)
                p = integrate(*p, *tw, CFG.dt_s)
                assert math.isclose(xs[c, k], p[0], abs_tol=1e-9)
                assert math.isclose(ys[c, k], p[1], abs_tol=1e-9)


def test_a_scan_taken_again_at_its_stamp_counts_once() -> None:
    """A graph's episode start hands the filter its first tick at the stamp of the sim's own
    start; the filter starts afresh, and the free-space test still compares each scan with
    the one ``movers.lag`` ticks before, as in one process."""
    once, twice = SafetyFilter(SHIPPED), SafetyFilter(SHIPPED)
    pose = (0.0, 0.0, 0.0)
    ped = [scan_with([(2.0, -1.0 + 0.1 * k, 0.25)]) for k in range(6)]
    twice.prepare(scan_with([(3.0, 3.0, 0.25)]), ANG, pose, 0.0)  # the world before its reset
    for k, r in enumerate(ped):
        a = once.prepare(r, ANG, pose, 0.1 * k)[1]
        b = twice.prepare(r, ANG, pose, 0.1 * k)[1]
        assert len(a) == len(b)
    assert len(a) == 1


def test_evade_waits_while_stopping_would_serve() -> None:
    """A pedestrian crossing 1.2 m ahead at 0.4 m/s meets the robot only if it drives on: the
    zones slow it, and the evade stage keeps out (``resting_hit``); told to evade whenever the
    filtered command runs into someone, it takes over."""
    frames = [(0.1 * k, [(1.2, -0.6 + 0.04 * (k - 5), 0.25)], None) for k in range(6)]
    v = run(SafetyFilter(SHIPPED), frames, 0.8, 0.0)
    assert v.kind in ("stop", "slowdown", "approach") and v.v < 0.8
    # scored over the whole horizon, undiscounted (the slowed command meets it after 1.5 s)
    always = dataclasses.replace(
        SHIPPED, evade=Evade(resting_hit=False, horizon_s=2.0, discount_mps=0.0)
    )
    assert run(SafetyFilter(always), frames, 0.8, 0.0).kind == "evade"


def test_lattice_scores_nearer_predictions_surer() -> None:
    """A command's score is its least clearance over the lattice's steps, a walker's distance
    t s ahead counting discount_mps x t more: hand-computed for two commands, 3 steps."""
    cfg = dataclasses.replace(
        SHIPPED, evade=dataclasses.replace(SHIPPED.evade, horizon_s=0.3, discount_mps=0.5)
    )
    f = SafetyFilter(cfg)
    assert f._evade_steps == 3
    ds = np.array([[2.0, 2.0, 2.0], [0.5, 0.4, 2.0]])  # centre distances to static returns
    dm = np.array([[0.9, 0.7, 0.6], [2.0, 2.0, 2.0]])  # ... and to the walker's prediction
    got = f._lattice_clearance(ds, dm)
    # walker contact at 0.45 m (radii 0.2 + 0.25): 0.45 + 0.05, 0.25 + 0.1, 0.15 + 0.15 -> 0.3
    # (undiscounted it would be 0.15); static contact at 0.2 m, never discounted: 0.3, 0.2, 1.8
    np.testing.assert_allclose(got, [0.3, 0.2])


def test_objects_beyond_the_commands_reach_are_left_out_exactly() -> None:
    """The zones roll out only the tracked objects that can come near the command's path; the
    time to contact is that of every object, in crowds with most of them far off."""
    rng = np.random.default_rng(2)
    f = SafetyFilter(CFG)
    hits = 0
    for _ in range(200):
        pts, movers, pose = random_scene(rng, 6.0, 60, 20, 1.5)
        v, w = random_command(rng)
        want = f.ttc(pose, *f.robot.clamp(v, w), pts, movers)[0]  # as the wheels drive it
        got = f.filter(v, w, pose, pts, movers).ttc
        assert got == want
        hits += math.isfinite(want)
    assert 20 < hits < 180


class _EveryObject(SafetyFilter):
    """The evade stage asking about every tracked object, as before it picked those in reach."""

    def _distances(self, xs, ys, static, pred, objects=None):  # type: ignore[no-untyped-def]
        return super()._distances(xs, ys, static, pred)


def test_the_evade_stage_leaves_out_only_objects_out_of_reach() -> None:
    """The evade stage rolls its lattice out against only the tracked objects it can reach; it
    decides as with every one of them (the same command and the same reason), in crowds that
    walk into a robot standing or driving, and it does evade in many of them."""
    rng = np.random.default_rng(4)
    f, every = SafetyFilter(SHIPPED), _EveryObject(SHIPPED)
    evaded = 0
    for _ in range(300):
        pts, movers, pose = random_scene(rng, 3.0, 30, 15, 1.5)
        v, w = random_command(rng)
        twist = (float(rng.uniform(-0.2, 0.8)), float(rng.uniform(-1.5, 1.5)))
        got = f.filter(v, w, pose, pts, movers, twist)
        assert got == every.filter(v, w, pose, pts, movers, twist)
        evaded += got.kind == "evade"
    assert evaded > 100


def test_stopping_bound_never_skips_a_stop_that_touches() -> None:
    """The evade stage's closed-form bound calls stopping clear only where the braking rollout
    finds no contact before the trigger time; and it does call it so, often."""
    rng = np.random.default_rng(3)
    f = SafetyFilter(SHIPPED)
    clear = 0
    for _ in range(400):
        pts, movers, pose = random_scene(rng, 3.5, 40, 5, 1.5)
        twist = (float(rng.uniform(-0.3, 1.2)), float(rng.uniform(-1.5, 1.5)))
        near, pred = f._static_clearance(pose, pts), f._predicted(movers)
        apart = (pred[0][:, 0] - pose[0]) ** 2 + (pred[1][:, 0] - pose[1]) ** 2
        if not f._stopping_clear(twist, near, apart):
            continue
        clear += 1
        xs, ys = f._ramp(pose, twist, np.zeros((1, 2)))
        ds, dm = f._distances(xs, ys, near[0], pred)
        assert (f._margin_clearance(ds, dm)[0, : f._evade_soon] >= 0.0).all()
    assert 40 < clear < 360


def test_slide_turns_along_a_wall_instead_of_stopping() -> None:
    # heading 1.2 rad, 0.4 m from the wall x = 0.4 (so it lies to the right front), turning
    # toward it: the zones hold the robot to a crawl; sliding turns it away at speed
    pose = (0.0, 0.0, 1.2)
    frames = [(0.0, [], 0.4)]
    held = run(SafetyFilter(CFG), frames, 0.6, -1.0, pose)
    assert held.kind == "approach" and held.v < 0.25
    cfg = dataclasses.replace(CFG, slide=dataclasses.replace(CFG.slide, enabled=True))
    f = SafetyFilter(cfg)
    slid = run(f, frames, 0.6, -1.0, pose)
    assert slid.kind == "slide" and slid.v == 0.6 and slid.w > 0.0
    assert f.interventions == 1
    # what it sends keeps clear of the wall over the slide's time, driven from rest within
    # the robot's accelerations (as the simulator steps it)
    k = round(cfg.slide.time_s / cfg.dt_s)
    cands = np.vstack([[slid.v, slid.w], f._slide_cands * np.array([0.6, 1.0])])
    xs, _ = f._ramp(pose, (0.0, 0.0), cands)
    assert (0.4 - xs[0, :k]).min() >= cfg.contact_static
    # and of the candidates that do, it is the nearest to the command asked for
    rb = f.robot
    off = abs(slid.v - 0.6) / rb.v_max + abs(slid.w + 1.0) / rb.w_max
    for (cv, cw), x in zip(cands[1:], xs[1:], strict=True):
        if (0.4 - x[:k]).min() >= cfg.contact_static:
            assert abs(cv - 0.6) / rb.v_max + abs(cw + 1.0) / rb.w_max >= off - 1e-12


def test_slide_stands_down_where_the_lidar_reads_its_minimum_range() -> None:
    # the wall 0.32 m from the centre: its returns lie within blind_m of the lidar's 0.3 m
    # minimum range, which nearer surfaces read too, so the zones' verdict stands
    cfg = dataclasses.replace(CFG, slide=dataclasses.replace(CFG.slide, enabled=True))
    f = SafetyFilter(cfg)
    pose = (0.0, 0.0, 1.2)
    assert f.robot.lidar_range_min + cfg.slide.blind_m > 0.32
    v = run(f, [(0.0, [], 0.32)], 0.6, -1.0, pose)
    assert v.kind == "stop" and v.v == 0.0


def test_slide_leaves_pedestrians_to_the_zones() -> None:
    # the head-on pedestrian of the zone test: what cuts the command moves, so no slide
    cfg = dataclasses.replace(CFG, slide=dataclasses.replace(CFG.slide, enabled=True))
    frames = [(0.5 + 0.1 * k, [(1.2 + 1.2 * 0.1 * (4 - k), 0.0, 0.25)], None) for k in range(5)]
    v = run(SafetyFilter(cfg), frames, 0.8, 0.0)
    assert v.kind == "stop" and v.v == 0.0


@pytest.mark.parametrize(
    ("block", "words"),
    [
        ("slide: {scales: [0.0, 1.0]}", "slide scales"),
        ("slide: {w_steps: 1}", "w_steps"),
        ("slide: {blind_m: -0.1}", "blind_m"),
        ("slide: {enabled: true, speed: 1}", "slide.speed"),
    ],
)
def test_a_bad_slide_block_is_refused_by_name(tmp_path, block: str, words: str) -> None:  # type: ignore[no-untyped-def]
    bad = tmp_path / "safety.yaml"
    bad.write_text(block + "\n")
    with pytest.raises(ConfigError) as e:
        load_safety_config(str(bad))
    assert words in str(e.value) and "safety.yaml" in str(e.value)
