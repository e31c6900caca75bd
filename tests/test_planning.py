"""Oracle shortest paths against exact answers; the high-level update rule; the metrics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from zenav.eval.metrics import Episode, intervals, summarize
from zenav.perception.core import PerceptionConfig
from zenav.planning.highlevel import DirectPolicy, HighLevel, HighLevelConfig
from zenav.planning.oracle import Oracle, OracleConfig
from zenav.worlds.scenario import scenario_from_dict

R = 0.2
ORACLE = Oracle(OracleConfig(resolution=0.05, robot_radius=R, ompl_time_s=0.3))


def room(walls: list, boxes: list | None = None, size: float = 10.0) -> object:
    return scenario_from_dict(
        {
            "name": f"t{len(walls)}-{len(boxes or [])}",
            "bounds": [0, 0, size, size],
            "walls": [[[0, 0], [size, 0], [size, size], [0, size], [0, 0]], *walls],
            "wall_thickness": 0.1,
            "boxes": boxes or [],
        }
    )


def taut_over_top(s: np.ndarray, g: np.ndarray, boundary: np.ndarray) -> float:
    """Exact-to-discretisation shortest path from s to g over the top of one convex obstacle
    given by a dense counter-clockwise boundary: tangent + boundary arc through the obstacle's
    highest point + tangent (the other side is closed by walls in these tests)."""
    top = int(np.argmax(boundary[:, 1]))
    best = math.inf

    def tangents(p: np.ndarray) -> tuple[int, int]:
        ang = np.unwrap(np.arctan2(boundary[:, 1] - p[1], boundary[:, 0] - p[0]))
        c = np.arctan2(*(boundary.mean(0) - p)[::-1])
        rel = (ang - c + math.pi) % (2 * math.pi) - math.pi
        return int(np.argmax(rel)), int(np.argmin(rel))

    seg = np.linalg.norm(np.diff(np.vstack([boundary, boundary[:1]]), axis=0), axis=1)
    cum = np.concatenate([[0], np.cumsum(seg)])
    total = cum[-1]
    for ts in tangents(s):
        for tg in tangents(g):
            ccw = (cum[tg] - cum[ts]) % total  # ts -> tg counter-clockwise
            via_ccw = (cum[top] - cum[ts]) % total <= ccw
            a = ccw if via_ccw else total - ccw
            best = min(
                best, float(np.linalg.norm(boundary[ts] - s) + a + np.linalg.norm(boundary[tg] - g))
            )
    return best


def rounded_rect(cx: float, cy: float, lx: float, ly: float, r: float, k: int = 400) -> np.ndarray:
    """The rectangle inflated by r, as a dense CCW boundary."""
    pts = []
    corners = [
        (cx + lx / 2, cy - ly / 2, -math.pi / 2),
        (cx + lx / 2, cy + ly / 2, 0.0),
        (cx - lx / 2, cy + ly / 2, math.pi / 2),
        (cx - lx / 2, cy - ly / 2, math.pi),
    ]
    for x, y, a0 in corners:
        for t in np.linspace(a0, a0 + math.pi / 2, k):
            pts.append((x + r * math.cos(t), y + r * math.sin(t)))
    return np.array(pts)


def test_straight_line_is_exact() -> None:
    sc = room([])
    sp = ORACLE.shortest(sc, (1.0, 1.0), (8.0, 6.0))
    exact = math.hypot(7, 5)
    assert abs(sp.length - exact) / exact < 0.01
    assert sp.astar_length >= sp.length - 1e-9  # the 8-connected grid is never shorter


def test_one_wall_within_one_percent() -> None:
    sc = room([[[5, 0], [5, 6]]])
    s, g = np.array([3.0, 3.0]), np.array([7.0, 3.0])
    sp = ORACLE.shortest(sc, tuple(s), tuple(g))
    # the wall as a rectangle (thickness 0.1, extended by half of it at each end), inflated
    exact = taut_over_top(s, g, rounded_rect(5.0, 3.0, 0.1, 6.1, R))
    assert abs(sp.length - exact) / exact < 0.01, (sp.length, exact)


def test_u_trap_within_one_percent_and_unreachable_is_inf() -> None:
    # U open to +y; start inside, goal outside to the left: the path wraps the left arm's tip
    sc = room([[[4, 7], [4, 4], [6, 4], [6, 7]]])
    s, g = np.array([5.0, 5.0]), np.array([3.0, 5.0])
    sp = ORACLE.shortest(sc, tuple(s), tuple(g))
    exact = taut_over_top(s, g, rounded_rect(4.0, 5.5, 0.1, 3.1, R))
    assert abs(sp.length - exact) / exact < 0.01, (sp.length, exact)
    boxed = room([[[3, 3], [7, 3], [7, 7], [3, 7], [3, 3]]])
    assert not ORACLE.shortest(boxed, (5.0, 5.0), (1.0, 1.0)).reachable


def test_distance_field_does_not_leak_through_walls() -> None:
    sc = room([[[5, 0], [5, 10]]])  # a full wall: the right half is unreachable
    grid = ORACLE.grid(sc)
    f = grid.distance_field(2.0, 5.0)
    assert math.isinf(f.value(8.0, 5.0))
    assert math.isclose(f.value(2.0, 8.0), 3.0, rel_tol=0.02)
    # a point touching the wall reads its free neighbour, not the far side
    assert f.value(4.75, 5.0) < 3.0


PCFG = PerceptionConfig()
FREE_MAP = np.zeros((PCFG.lomap_size, PCFG.lomap_size), np.uint8)
MASK = np.ones(225, bool)


def _hl(**kw: float) -> HighLevel:
    cfg = HighLevelConfig(final_leg=False, **kw)  # type: ignore[arg-type]
    return HighLevel(cfg, PCFG, DirectPolicy(3.0))


def test_update_fires_at_update_distance() -> None:
    hl = _hl()
    hl.set_goal(10.0, 0.0, 1)
    d = hl.step(0.0, (0.0, 0.0, 0.0), FREE_MAP, MASK, 0.5)
    assert d.new and d.reason == "new_goal" and (d.x, d.y) == (3.0, 0.0)
    d = hl.step(1.0, (2.4, 0.0, 0.0), FREE_MAP, MASK, 0.5)  # 0.6 m away: keep
    assert not d.new and d.reason == "hold" and d.x == 3.0
    d = hl.step(1.1, (2.6, 0.0, 0.0), FREE_MAP, MASK, 0.5)  # 0.4 m < d_u: next one
    assert d.new and d.reason == "reached" and math.isclose(d.x, 5.6)
    d = hl.step(1.2, (3.7, 0.0, 0.0), FREE_MAP, MASK, 2.0)  # congestion raises d_u to 2 m
    assert d.new and d.reason == "reached"


def test_forced_update_after_30_s_of_sim_time() -> None:
    hl = _hl()
    hl.set_goal(10.0, 0.0, 1)
    hl.step(100.0, (0.0, 0.0, 0.0), FREE_MAP, MASK, 0.5)
    assert not hl.step(129.9, (0.0, 0.0, 0.0), FREE_MAP, MASK, 0.5).new
    d = hl.step(130.0, (0.0, 0.0, 0.0), FREE_MAP, MASK, 0.5)
    assert d.new and d.reason == "timeout"


def test_reached_and_failed() -> None:
    hl = _hl(time_limit_s=50.0)
    hl.set_goal(1.0, 0.0, 7)
    assert hl.step(0.0, (0.0, 0.0, 0.0), FREE_MAP, MASK, 0.5).state == "navigating"
    d = hl.step(5.0, (0.6, 0.0, 0.0), FREE_MAP, MASK, 0.5)
    assert d.state == "reached" and not d.active
    hl.set_goal(9.0, 0.0, 8)
    hl.step(10.0, (0.0, 0.0, 0.0), FREE_MAP, MASK, 0.5)
    assert hl.step(60.1, (0.0, 0.0, 0.0), FREE_MAP, MASK, 0.5).state == "failed"


def test_final_leg_drives_straight_to_a_visible_goal() -> None:
    hl = HighLevel(HighLevelConfig(final_leg=True), PCFG, DirectPolicy(3.0))
    hl.set_goal(4.0, 0.0, 1)
    d = hl.step(0.0, (0.0, 0.0, 0.0), FREE_MAP, MASK, 0.5)
    assert d.reason == "final" and (d.x, d.y) == (4.0, 0.0)


def test_a_map_showing_the_goal_between_decisions_makes_the_next_tick_a_decision() -> None:
    """Watching for the final leg: a goal hidden at the decision, then shown by a tick's map,
    makes the next tick a decision: the policy's sub-goal from there when that tick's map hides
    the goal again, the final leg when it still shows it; without watching, nothing changes
    between decisions."""
    wall = FREE_MAP.copy()
    c = PCFG.lomap_size // 2
    wall[c + 10 : c + 12, c - 6 : c + 7] = 1  # a wall across the way, 0.5 m ahead
    for watch in (True, False):
        hl = HighLevel(HighLevelConfig(final_leg_watch=watch), PCFG, DirectPolicy(3.0))
        hl.set_goal(4.0, 0.0, 1)
        d = hl.step(0.0, (0.0, 0.0, 0.0), wall, MASK, 0.5)
        assert d.reason == "new_goal"  # hidden behind the wall: the policy's sub-goal
        assert hl.see((0.0, 0.0, 0.0), FREE_MAP) == watch  # the next map shows the goal
        d = hl.step(0.1, (0.5, 0.0, 0.0), wall, MASK, 0.5)
        assert (d.reason == "sighted") == watch and d.new == watch  # hidden again: the policy
        if watch:
            assert (d.x, d.y, d.sector) == (3.5, 0.0, -1) and d.subgoals == 2
        hl.see((0.5, 0.0, 0.0), FREE_MAP)
        d = hl.step(0.2, (0.5, 0.0, 0.0), FREE_MAP, MASK, 0.5)
        assert (d.reason == "final") == watch and d.new == watch
        if watch:
            assert (d.x, d.y, d.sector) == (4.0, 0.0, -1) and d.subgoals == 3
            assert not hl.see((0.5, 0.0, 0.0), FREE_MAP)  # on the final leg: nothing to see
            assert hl.step(0.3, (0.6, 0.0, 0.0), FREE_MAP, MASK, 0.5).reason == "hold"


def test_a_line_to_the_sub_goal_blocked_in_maps_in_a_row_makes_the_next_tick_a_decision() -> None:
    """``lost_sight_ticks`` 2: two tick maps in a row that show the line to the sub-goal through
    an occupied cell make the next tick a decision ("lost"); one, then a clear map, does not;
    a wall beside the line, as the robot touches it, does not block it; off (0), nothing."""
    c = PCFG.lomap_size // 2
    across = FREE_MAP.copy()
    across[c + 10 : c + 12, c - 6 : c + 7] = 1  # a wall across the line, 0.5 m ahead
    beside = FREE_MAP.copy()
    beside[c - 6 : c + 40, c + 4 : c + 6] = 1  # a wall along the line, 0.2 m to its left
    for n in (2, 0):
        hl = _hl(lost_sight_ticks=n)
        hl.set_goal(10.0, 0.0, 1)
        assert hl.step(0.0, (0.0, 0.0, 0.0), FREE_MAP, MASK, 0.5).reason == "new_goal"
        pose = (0.2, 0.0, 0.0)
        assert hl.wants_sight(pose) == bool(n)
        for seen in (across, FREE_MAP, across, beside):  # never two blocked in a row
            hl.see(pose, seen)
            assert not hl.needs_map(0.1, pose, 0.5)
            assert hl.step(0.1, pose, None, None, 0.5).reason == "hold"
        for _ in range(2):
            hl.see(pose, across)
        assert hl.needs_map(0.2, pose, 0.5) == bool(n)
        d = hl.step(0.2, pose, FREE_MAP, MASK, 0.5)
        assert (d.reason == "lost") == bool(n) and d.new == bool(n)
        if n:
            assert (d.x, d.y) == (3.2, 0.0) and d.subgoals == 2 and hl.lost == 0
    with pytest.raises(ValueError, match="lost_sight_ticks"):
        HighLevelConfig(lost_sight_ticks=-1).validate()


def test_with_lost_static_ticks_only_what_stood_there_before_counts_as_lost() -> None:
    """``lost_static_ticks`` 3: a wall across the line counts once the map 3 ticks before
    showed it too, matched in the odometry frame while the robot drives on (a walker that
    steps into the way does not count at first); with it 0, at once."""
    c, res = PCFG.lomap_size // 2, PCFG.lomap_resolution

    def wall_at(x_wall: float, x_robot: float) -> np.ndarray:
        m = FREE_MAP.copy()
        i = c + int(round((x_wall - x_robot) / res))
        m[i : i + 2, c - 6 : c + 7] = 1
        return m

    for k in (3, 0):
        hl = _hl(lost_sight_ticks=2, lost_static_ticks=k)
        hl.set_goal(10.0, 0.0, 1)
        hl.step(0.0, (0.0, 0.0, 0.0), FREE_MAP, MASK, 0.5)
        seen = [FREE_MAP] * 3 + [wall_at(1.5, 0.1 * t) for t in range(3, 8)]
        lost = []
        for t, m in enumerate(seen):
            hl.see((0.1 * t, 0.0, 0.0), m)
            lost.append(hl.lost)
        assert lost == ([0, 0, 0, 0, 0, 0, 1, 2] if k else [0, 0, 0, 1, 2, 3, 4, 5])
    with pytest.raises(ValueError, match="lost_static_ticks"):
        HighLevelConfig(lost_static_ticks=-1).validate()


def _ep(
    success: bool, collisions: int, length: float, time: float, shortest: float = 10.0
) -> Episode:
    return Episode(
        index=0,
        seed=0,
        success=success,
        collisions=collisions,
        path_length=length,
        time=time,
        shortest_length=shortest,
        v_max=1.0,
    )


def test_metrics_on_hand_made_episodes() -> None:
    eps = [
        _ep(True, 0, 10.0, 10.0),
        _ep(True, 2, 20.0, 40.0),
        _ep(False, 1, 3.0, 60.0),
        _ep(True, 0, 12.5, 20.0),
    ]
    m = summarize(eps)
    assert m["SR"] == 75.0 and m["SRN"] == 50.0 and m["CT"] == 0.75
    assert math.isclose(m["SPL"], 100 * (1 + 0.5 + 0 + 0.8) / 4)
    assert math.isclose(m["SNT"], 100 * (1 + 0.25 + 0 + 0.5) / 4)
    with pytest.raises(ValueError):
        summarize([])


def test_rate_intervals_are_wilsons_by_hand() -> None:
    """SR and SRN get Wilson's score interval: (p + z^2/2n +- z sqrt(p(1-p)/n + z^2/4n^2)) /
    (1 + z^2/n), z the normal quantile of the level (1.959964 at 95 %)."""
    eps = [_ep(True, 0, 10.0, 10.0)] * 5 + [_ep(True, 1, 10.0, 10.0)] * 2 + [_ep(False, 0, 1, 60)]
    z, n = 1.959963984540054, len(eps)

    def wilson(k: int) -> list[float]:
        p = k / n
        mid, half = p + z * z / (2 * n), z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
        return [100 * (mid - half) / (1 + z * z / n), 100 * (mid + half) / (1 + z * z / n)]

    ci = intervals(eps, 0.95, 500, 0)
    for key, k in (("SR", 7), ("SRN", 5)):
        assert ci[key] == pytest.approx(wilson(k), abs=1e-9), key
        assert ci[key][0] < 100 * k / n < ci[key][1]
    # no success at all: the interval starts at 0 and still admits some
    none = intervals([_ep(False, 0, 1.0, 60.0)] * 10, 0.95, 500, 0)
    assert none["SR"][0] == pytest.approx(0.0, abs=1e-9) and 20 < none["SR"][1] < 35


def test_mean_intervals_bracket_the_mean_and_repeat_for_a_seed() -> None:
    """CT and SPL: a seeded bootstrap round the cell's mean, the same for the same seed, wider
    at a higher level; a cell whose episodes all read alike has that value as its interval,
    and one episode gives none."""
    eps = [_ep(i % 3 != 0, i % 4, 10.0 + i, 30.0) for i in range(30)]
    m, ci = summarize(eps), intervals(eps, 0.9, 1000, 1)
    for key in ("CT", "SPL"):
        lo, hi = ci[key]
        assert lo < m[key] < hi, key
    assert intervals(eps, 0.9, 1000, 1) == ci
    wide = intervals(eps, 0.99, 1000, 1)
    assert wide["CT"][0] < ci["CT"][0] and wide["CT"][1] > ci["CT"][1]
    alike = intervals([_ep(True, 0, 10.0, 10.0)] * 6, 0.95, 1000, 0)
    assert alike["CT"] == [0.0, 0.0] and alike["SPL"] == [100.0, 100.0]
    assert set(intervals([_ep(True, 0, 10.0, 10.0)], 0.95, 1000, 0)) == {"SR", "SRN"}


def test_needs_map_says_when_step_chooses() -> None:
    """needs_map is true exactly on the ticks step chooses a sub-goal on; on the others step
    runs without the maps; a tick that chooses without them is refused."""
    hl = _hl(time_limit_s=50.0)
    assert not hl.needs_map(0.0, (0.0, 0.0, 0.0), 0.5)  # no goal yet
    hl.set_goal(10.0, 0.0, 1)
    ticks = [(0.1 * k, (0.15 * k, 0.0, 0.0)) for k in range(40)] + [(45.0, (6.0, 0.0, 0.0))]
    ticks += [(80.0, (6.0, 0.0, 0.0))]  # past the time limit: failed, nothing to choose
    news = 0
    for t, pose in ticks:
        need = hl.needs_map(t, pose, 0.5)
        d = hl.step(t, pose, FREE_MAP if need else None, MASK if need else None, 0.5)
        assert need == d.new, (t, pose)
        news += d.new
    assert news >= 3 and d.state == "failed"
    hl.set_goal(12.0, 0.0, 2)
    with pytest.raises(ValueError, match="LOMap"):
        hl.step(90.0, (6.0, 0.0, 0.0), None, None, 0.5)


def test_ticks_that_need_no_congestion_step_alike_for_every_update_distance() -> None:
    """needs_congestion false: step gives the same decision for every d_u perception can send
    (the high-level service then answers on odometry alone); true on some ticks, false on
    others, along a drive with sub-goals near and far."""
    import copy

    hl = _hl(time_limit_s=50.0)
    hl.set_goal(10.0, 0.0, 1)
    lo, hi = hl.pcfg.update_min, hl.pcfg.update_max
    rng = np.random.default_rng(0)
    seen = {True: 0, False: 0}
    for k in range(60):
        t, pose = 0.1 * k, (0.12 * k, float(rng.normal(0, 0.05)), 0.0)
        need = hl.needs_congestion(t, pose)
        seen[need] += 1
        d_u = float(rng.uniform(lo, hi))
        if not need:
            outs = []
            for du in (lo, hi, d_u):
                other = copy.deepcopy(hl)
                m = other.needs_map(t, pose, du)
                outs.append(other.step(t, pose, FREE_MAP if m else None, MASK if m else None, du))
            assert outs[0] == outs[1] == outs[2], (t, pose)
        m = hl.needs_map(t, pose, d_u)
        hl.step(t, pose, FREE_MAP if m else None, MASK if m else None, d_u)
    assert seen[True] and seen[False]
