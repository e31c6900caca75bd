"""The mapless local planner (zenav/planning/local.py): hand-built LOMaps."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from zenav.perception.core import FREE, OCCUPIED, UNKNOWN, load_perception_config, sector_polar
from zenav.planning.highlevel import (
    TRAIL_PAD,
    DirectPolicy,
    HighLevelConfig,
    HighLevelObs,
    make_subgoal_policy,
)
from zenav.planning.local import (
    LocalPlannerConfig,
    LocalPlannerPolicy,
    local_field,
    local_sector,
)

PCFG = load_perception_config()
N, RES = PCFG.lomap_size, PCFG.lomap_resolution
POLAR = sector_polar(PCFG)
NO_TRAIL = np.full((1, 2), TRAIL_PAD)
ALL = np.ones(len(POLAR), bool)


def cell(x: float, y: float) -> tuple[int, int]:
    return int(math.floor(x / RES + N / 2)), int(math.floor(y / RES + N / 2))


def field(lomap: np.ndarray, gx: float, gy: float, trail: np.ndarray = NO_TRAIL, **kw: float):
    c = LocalPlannerConfig(**kw)  # type: ignore[arg-type]
    return local_field(
        lomap, gx, gy, RES, c.inflate, c.unknown_cost, trail, c.trail_cost, c.trail_radius
    )


def test_open_map_distances_are_straight_lines_to_the_goal_on_or_off_the_map():
    """All free: the field is the 8-connected grid distance, within a cell of the straight
    line, from a goal on the map or through the border towards one beyond it."""
    free = np.full((N, N), FREE, np.uint8)
    f = field(free, 3.0, 0.0)
    assert f[cell(3.0, 0.0)] == 0.0
    assert abs(f[cell(0.0, 0.0)] - 3.0) <= RES
    far = field(free, 20.0, 0.0)  # beyond the map's 6 m: the border starts at its distance
    assert abs(far[cell(0.0, 0.0)] - 20.0) <= 2 * RES
    assert far[cell(5.0, 0.0)] < far[cell(0.0, 0.0)] < far[cell(-5.0, 0.0)]


def test_walls_block_unknown_costs_more_and_the_trail_costs_more():
    lomap = np.full((N, N), FREE, np.uint8)
    i, _ = cell(2.0, 0.0)
    lomap[i, :] = OCCUPIED  # a wall across the whole map 2 m ahead
    f = field(lomap, 4.0, 0.0)
    assert not np.isfinite(f[cell(0.0, 0.0)])  # no way round on this map
    lomap[i, cell(0.0, 3.0)[1] :] = FREE  # a gap from 3 m to the left
    f = field(lomap, 4.0, 0.0)
    # round through the gap: at least 2 x hypot(2, 3) m, against 4 straight through
    assert np.isfinite(f[cell(0.0, 0.0)]) and f[cell(0.0, 0.0)] > 2 * math.hypot(2.0, 3.0) - RES
    unknown = np.full((N, N), UNKNOWN, np.uint8)
    free = np.full((N, N), FREE, np.uint8)
    here = cell(0.0, 0.0)
    assert field(unknown, 3.0, 0.0)[here] == field(free, 3.0, 0.0)[here]  # optimistic
    assert field(unknown, 3.0, 0.0, unknown_cost=2.0)[here] > 2 * 3.0 - RES
    trail = np.array([[1.5, 0.0]])
    assert field(free, 3.0, 0.0, trail)[here] > field(free, 3.0, 0.0)[here]


def test_it_chooses_the_way_round_a_wall_and_away_from_where_it_has_been():
    """A wall 2 m ahead, 5 m wide, the goal behind it: the chosen sub-goal leads round one
    end; with the robot's past positions by the left end, round the right one."""
    lomap = np.full((N, N), FREE, np.uint8)
    i, _ = cell(2.0, 0.0)
    lo, hi = cell(0.0, -2.5)[1], cell(0.0, 2.5)[1]
    lomap[i, lo:hi] = OCCUPIED
    # the mask, as perception's would: no sector whose straight way crosses the wall
    x, y = POLAR[:, 0] * np.cos(POLAR[:, 1]), POLAR[:, 0] * np.sin(POLAR[:, 1])
    crosses = (x > 2.0 - 0.3) & (np.abs(2.0 * np.tan(POLAR[:, 1])) < 2.5 + 0.3)
    mask = ~crosses
    cfg = LocalPlannerConfig()
    k = local_sector(lomap, (5.0, 0.0), mask, POLAR, NO_TRAIL, RES, cfg)
    assert abs(y[k]) > 2.0  # towards an end of the wall, not up to it
    left = np.array([[1.0, 2.0], [2.0, 2.8], [3.0, 2.8]])
    assert y[local_sector(lomap, (5.0, 0.0), mask, POLAR, left, RES, cfg)] < -2.0
    right = left * [1, -1]
    assert y[local_sector(lomap, (5.0, 0.0), mask, POLAR, right, RES, cfg)] > 2.0


def test_the_mask_is_respected_and_an_empty_one_falls_back():
    free = np.full((N, N), FREE, np.uint8)
    cfg = LocalPlannerConfig()
    best = local_sector(free, (4.0, 0.0), ALL, POLAR, NO_TRAIL, RES, cfg)
    mask = ALL.copy()
    mask[best] = False
    other = local_sector(free, (4.0, 0.0), mask, POLAR, NO_TRAIL, RES, cfg)
    assert other != best and mask[other]
    assert local_sector(free, (4.0, 0.0), ~ALL, POLAR, NO_TRAIL, RES, cfg) == -1
    pol = LocalPlannerPolicy(PCFG, cfg, DirectPolicy(100.0))
    lomaps = np.stack([free] * 4)
    d, th, k = pol.choose(HighLevelObs(lomaps, ~ALL, (4.0, 0.3)))
    assert (d, th, k) == (4.0, 0.3, -1)  # the direct fallback
    d, th, k = pol.choose(HighLevelObs(lomaps, ALL, (4.0, 0.0)))
    assert k == best and (d, th) == (POLAR[k, 0], POLAR[k, 1])


def test_config_is_checked_and_the_policy_is_named_local():
    with pytest.raises(ValueError, match="unknown_cost"):
        LocalPlannerConfig(unknown_cost=0.5).validate()
    assert isinstance(
        make_subgoal_policy(HighLevelConfig(policy="local"), PCFG), LocalPlannerPolicy
    )


#: The shipped sub-goal model with the settings it was trained with (no tie-break).
LEARNED = HighLevelConfig(
    policy="ddqn",
    model="models/highlevel_ddqn_nstep_long.safetensors",
    goal_sigma=0.5,
    trail=16,
    trail_sigma=0.5,
)


def test_the_tie_break_takes_the_planners_pick_among_near_values_only():
    """The learned policy's values decide unless another allowed sector is within the
    margin of the best; then the one the planner puts nearest the goal. Masked sectors never
    count, however near the goal."""
    from zenav.planning.ddqn import MASKED_Q
    from zenav.planning.local import LocalTieBreak

    free = np.full((N, N), FREE, np.uint8)
    obs = HighLevelObs(np.stack([free] * 4), ALL, (4.0, 0.0))
    toward = local_sector(free, (4.0, 0.0), ALL, POLAR, NO_TRAIL, RES, LocalPlannerConfig())
    away = int(np.argmax(POLAR[:, 0] * -np.cos(POLAR[:, 1])))  # the farthest point behind
    q = np.zeros(len(POLAR))
    q[away], q[toward] = 10.0, 9.5  # every other sector 10 below the best
    assert LocalTieBreak(PCFG, LocalPlannerConfig(), 0.4)(obs, q) == away
    assert LocalTieBreak(PCFG, LocalPlannerConfig(), 1.0)(obs, q) == toward
    masked = HighLevelObs(obs.lomaps, ALL & (np.arange(len(POLAR)) != toward), (4.0, 0.0))
    q_masked = np.where(masked.mask, q, MASKED_Q)
    k = LocalTieBreak(PCFG, LocalPlannerConfig(), 1.0)(masked, q_masked)
    assert k == away  # the planner's own pick is masked: no other sector within the margin
    with pytest.raises(ValueError, match="positive"):
        LocalTieBreak(PCFG, LocalPlannerConfig(), 0.0)


def test_a_tie_margin_gives_the_learned_policy_the_tie_break():
    from zenav.planning.ddqn import DDQNPolicy
    from zenav.planning.local import LocalTieBreak

    base = LEARNED
    plain = make_subgoal_policy(base, PCFG)
    assert isinstance(plain, DDQNPolicy) and plain.tie_break is None
    tied = make_subgoal_policy(dataclasses.replace(base, tie_margin=1.0), PCFG)
    assert isinstance(tied, DDQNPolicy) and isinstance(tied.tie_break, LocalTieBreak)
    with pytest.raises(ValueError, match="tie_margin"):
        dataclasses.replace(base, tie_margin=-1.0).validate()


def test_a_lost_tie_margin_gives_the_lost_decisions_their_own_tie_break():
    """``lost_tie_margin`` 1000 (wider than the network's values spread): a decision whose line
    was lost takes the local planner's pick among every allowed sector; the others keep the
    network's (here its argmax)."""
    from zenav.planning.ddqn import DDQNPolicy

    cfg = dataclasses.replace(LEARNED, lost_tie_margin=1000.0)
    pol = make_subgoal_policy(cfg, PCFG)
    assert isinstance(pol, DDQNPolicy) and pol.tie_break is None
    free = np.full((N, N), FREE, np.uint8)
    goal = (4.0, 2.5)
    obs = HighLevelObs(np.stack([free] * 4), ALL, goal)
    toward = local_sector(free, goal, ALL, POLAR, NO_TRAIL, RES, LocalPlannerConfig())
    learned = int(np.argmax(pol.q_values(obs)))
    assert learned != toward  # the two choices differ here, so the test tells them apart
    assert pol.choose(obs)[2] == learned
    assert pol.choose(dataclasses.replace(obs, reason="lost"))[2] == toward
    with pytest.raises(ValueError, match="lost_tie_margin"):
        dataclasses.replace(cfg, lost_tie_margin=-1.0).validate()


def test_the_numpy_dijkstra_is_the_oracles_bit_for_bit():
    """The local planner's geodesic (numpy, so the services load no numba) against the
    oracle's compiled Dijkstra: random maps, per-cell costs, a seeded cell or a seeded border,
    equal to the last bit."""
    from zenav.planning.local import geodesic
    from zenav.planning.oracle import geodesic as compiled

    rng = np.random.default_rng(0)
    for t in range(40):
        free = rng.random((N, N)) > rng.uniform(0.05, 0.4)
        step = np.where(rng.random((N, N)) < 0.3, rng.uniform(1.0, 4.0, (N, N)), 1.0)
        seeds = np.full((N, N), np.inf)
        if t % 2:
            i, j = rng.integers(N, size=2)
            free[i, j], seeds[i, j] = True, 0.0
        else:
            seeds[0, :], seeds[:, 0] = rng.uniform(5, 20, N), rng.uniform(5, 20, N)
        ours, theirs = geodesic(free, step, seeds, RES), compiled(free, step, seeds, RES)
        assert np.array_equal(ours, theirs)
        assert np.isfinite(ours).any()
