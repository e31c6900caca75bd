"""Perception core against hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from zenav.perception.core import (
    FREE,
    OCCUPIED,
    UNKNOWN,
    LoMapHistory,
    PerceptionConfig,
    adapt_scan,
    build_lomap,
    congestion,
    lomap_clear_path,
    min_pool,
    obstacle_list,
    padded_obstacles,
    polar_to_sector,
    sector_mask,
    sector_polar,
    update_distance,
)

CFG = PerceptionConfig()


def test_congestion_and_update_distance_hand_computed() -> None:
    # every beam at 2 m: C = 1 / log_3(3) = 1 -> d_u = 0.25 * 1 + 0.25 = 0.5
    assert math.isclose(congestion(np.full(1080, 2.0), CFG), 1.0)
    assert math.isclose(update_distance(1.0, CFG), 0.5)
    # every beam at 0.5 m: C = ln 3 / ln 1.5 = 2.7095 -> d_u = 0.25 * 2.7095 + 0.25 = 0.9274
    c = congestion(np.full(1080, 0.5), CFG)
    assert math.isclose(c, math.log(3) / math.log(1.5), rel_tol=1e-12)
    assert math.isclose(update_distance(c, CFG), 0.25 * c + 0.25)
    # half the beams see nothing: they add 0
    r = np.full(1080, 2.0)
    r[:540] = np.inf
    assert math.isclose(congestion(r, CFG), 0.5)
    # very crowded: clipped to 2 m
    assert update_distance(congestion(np.full(1080, 0.3), CFG), CFG) <= 2.0
    assert update_distance(20.0, CFG) == 2.0 and update_distance(0.0, CFG) == 0.5


def test_min_pool_and_threat_order() -> None:
    r = np.full(1080, np.inf)
    r[35] = 1.0  # block 1
    r[95] = 2.5  # block 3
    r[100] = 2.5  # block 3 too: same min, first index kept
    r[400] = 2.5  # block 13, same distance as block 3
    r[700] = 4.0  # beyond d_s = 3 m: pooled but not an obstacle
    pooled, bearings = min_pool(r.astype(np.float32), CFG)
    assert pooled.shape == (36,)
    assert (
        pooled[1] == 1.0
        and pooled[3] == 2.5
        and pooled[13] == 2.5
        and pooled[23] == 4.0
        and pooled[0] == 6.0
    )
    ang = CFG.angles()
    assert math.isclose(bearings[1], ang[35])
    obs = obstacle_list(pooled, bearings, CFG)
    # farthest first, nearest last; the two at 2.5 m by theta descending
    assert obs.shape == (3, 2)
    assert list(obs[:, 0]) == [2.5, 2.5, 1.0]
    assert obs[0, 1] > obs[1, 1]
    assert math.isclose(obs[0, 1], ang[400], abs_tol=1e-6) and math.isclose(
        obs[2, 1], ang[35], abs_tol=1e-6
    )
    padded = padded_obstacles(obs, CFG)
    assert (
        padded.shape == (36, 2)
        and (padded[:33, 0] == 3.0).all()
        and np.array_equal(padded[33:], obs)
    )


def test_scan_adapter_resamples_a_turtlebot_lds() -> None:
    # 360 beams from 0 rad, 0.12-3.5 m; a wall 1 m ahead spanning +-10 deg; one NaN, one 0
    n = 360
    src = np.full(n, np.inf, np.float32)
    src[:11] = 1.0
    src[-10:] = 1.0
    src[180] = np.nan
    src[90] = 0.0
    out, invalid = adapt_scan(src, 0.0, 2 * math.pi / n, 0.12, 3.5, CFG)
    ang = CFG.angles()
    ahead = np.abs(ang) < math.radians(9.5)
    assert out.shape == (1080,) and np.all(out[ahead] == 1.0)
    assert np.isinf(out[np.abs(ang - 1.0) < 0.01]).all()
    assert 0 < invalid < 0.01  # the two bad beams, three policy beams each
    assert np.isnan(out[np.abs(ang - math.pi / 2) < 0.004]).all()


def test_scan_adapter_flags_a_mostly_invalid_scan() -> None:
    src = np.full(1080, np.nan, np.float32)
    src[:100] = 2.0
    _, invalid = adapt_scan(src, -math.pi, 2 * math.pi / 1080, 0.3, 6.0, CFG)
    assert invalid > CFG.max_invalid_fraction


def _adapt_by_definition(src, angle_min, inc, rmin, rmax):
    """The adapter's docstring, beam by beam."""
    out = np.full(CFG.beams, np.nan)
    for b, a in enumerate(CFG.angles()):
        i = round(((a - angle_min) % (2 * math.pi)) / inc)
        if len(src) * inc >= 2 * math.pi - 1e-6:
            i %= len(src)
        elif i >= len(src):
            continue
        x = float(src[i])
        if math.isnan(x) or x < rmin:
            continue
        out[b] = math.inf if x > rmax or x > CFG.range_max else max(x, CFG.range_min)
    return out.astype(np.float32)


@pytest.mark.parametrize(
    "n, angle_min, rmin, rmax",
    [
        (1080, -math.pi, 0.3, 6.0),
        (360, 0.0, 0.12, 3.5),
        (720, -2.0, 0.05, 12.0),
        (500, -1.2, 0.1, 8),
    ],
)
def test_front_equals_its_definitions_on_random_scans(n, angle_min, rmin, rmax) -> None:
    rng = np.random.default_rng(n)
    inc = (2 * math.pi if n != 500 else 4.0) / n  # the last covers 229 deg only
    for _ in range(5):
        src = rng.uniform(-0.5, rmax * 1.5, n).astype(np.float32)
        src[rng.random(n) < 0.1] = np.nan
        src[rng.random(n) < 0.1] = np.inf
        src[rng.random(n) < 0.02] = -np.inf
        src[: rng.integers(0, 60)] = np.nan  # an unknown block
        want = _adapt_by_definition(src, angle_min, inc, rmin, rmax)
        got, invalid = adapt_scan(src, angle_min, inc, rmin, rmax, CFG)
        np.testing.assert_array_equal(got, want)
        assert invalid == np.isnan(want).mean()
        pooled, bearings = min_pool(got, CFG)
        blocks = np.where(np.isfinite(got), got, CFG.range_max).reshape(-1, CFG.pool)
        np.testing.assert_array_equal(pooled, blocks.min(axis=1))
        k = blocks.argmin(axis=1)  # the first nearest beam of each block
        np.testing.assert_array_equal(bearings, CFG.angles().reshape(-1, CFG.pool)[range(36), k])
        fin = got[np.isfinite(got)].astype(np.float64)
        c = sum(math.log(CFG.safe_distance) / math.log(x + 1.0) for x in fin) / CFG.beams
        assert math.isclose(congestion(got, CFG), c, rel_tol=1e-12)


def test_lomap_ray_tracing() -> None:
    r = np.full(1080, np.inf, np.float32)
    ang = CFG.angles()
    front = np.abs(ang) < 0.3
    r[front] = (2.0 / np.cos(ang[front])).astype(np.float32)  # a wall 2 m ahead
    r[np.abs(ang - math.pi / 2) < 0.3] = np.nan  # unknown to the left
    m = build_lomap(r, CFG)
    c = CFG.lomap_size // 2
    res = CFG.lomap_resolution
    assert m[c, c] == FREE
    assert m[c + int(1.0 / res), c] == FREE  # 1 m ahead: traversed
    assert m[c + int(2.0 / res), c] == OCCUPIED  # the hit
    assert m[c + int(2.0 / res) + 3, c] == UNKNOWN  # behind the wall
    assert m[c, c + int(3.0 / res)] == UNKNOWN  # the unknown beam's direction stays unknown
    assert m[c - int(3.0 / res), c] == FREE  # behind the robot: nothing within range


def _random_scans(n: int, seed: int = 0) -> list[np.ndarray]:
    """Scans of random rooms: piecewise-smooth ranges with gaps (no return) and unknown beams."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        r = np.repeat(rng.uniform(0.3, 7.0, 40), 27) + rng.normal(0, 0.05, 1080)
        r = np.clip(r, CFG.range_min, None)
        r[r > CFG.range_max] = np.inf
        r[rng.random(1080) < 0.05] = np.nan
        out.append(r.astype(np.float32))
    return out


def test_lomap_matches_marching_every_beam() -> None:
    """The precomputed ray table gives exactly what marching each beam cell by cell does."""
    size, res = CFG.lomap_size, CFG.lomap_resolution
    step, half = res * CFG.lomap_step, size / 2.0
    for r in _random_scans(6):
        ref = np.full((size, size), UNKNOWN, np.uint8)
        for a, rb in zip(CFG.angles(), r.astype(np.float64), strict=True):
            if np.isnan(rb):
                continue
            t, reach = 0.0, rb if np.isfinite(rb) else CFG.range_max
            while t < reach:
                i = math.floor(math.cos(a) * t / res + half)
                j = math.floor(math.sin(a) * t / res + half)
                if not (0 <= i < size and 0 <= j < size):
                    break
                ref[i, j] = FREE
                t += step
        for a, rb in zip(CFG.angles(), r.astype(np.float64), strict=True):
            if np.isfinite(rb):
                i = math.floor(math.cos(a) * rb / res + half)
                j = math.floor(math.sin(a) * rb / res + half)
                if 0 <= i < size and 0 <= j < size:
                    ref[i, j] = OCCUPIED
        np.testing.assert_array_equal(build_lomap(r, CFG), ref)


def test_sector_mask_matches_checking_every_return() -> None:
    """The candidate-pair mask equals the definition tested against every return: point clear
    by robot_radius + sector_margin, straight path clear by robot_radius + path_margin, seen
    that far."""
    pol = sector_polar(CFG)
    pts = np.stack([pol[:, 0] * np.cos(pol[:, 1]), pol[:, 0] * np.sin(pol[:, 1])], axis=1)
    ang = CFG.angles()
    for cfg in (
        CFG,
        PerceptionConfig(sector_margin=0.3),
        PerceptionConfig(robot_radius=0.4),
        PerceptionConfig(path_margin=0.1),
    ):
        pc, pth = cfg.robot_radius + cfg.sector_margin, cfg.robot_radius + cfg.path_margin
        for r in _random_scans(8, seed=1):
            rr = r.astype(np.float64)
            hit = np.isfinite(rr)
            h = np.stack([rr[hit] * np.cos(ang[hit]), rr[hit] * np.sin(ang[hit])], axis=1)
            px, py = pts[:, :1], pts[:, 1:]
            near_point = (h[:, 0] - px) ** 2 + (h[:, 1] - py) ** 2 < pc * pc
            t = np.clip((h[:, 0] * px + h[:, 1] * py) / (px * px + py * py), 0.0, 1.0)
            near_path = (h[:, 0] - t * px) ** 2 + (h[:, 1] - t * py) ** 2 < pth * pth
            b = np.rint(np.mod(pol[:, 1] - cfg.angle_min, 2 * math.pi) / cfg.increment)
            seen = np.where(np.isnan(rr), -1.0, rr)[b.astype(int) % cfg.beams] >= pol[:, 0]
            ref = ~(near_point | near_path).any(axis=1) & seen
            np.testing.assert_array_equal(sector_mask(r, cfg), ref)


def test_sector_mapping_round_trips() -> None:
    pol = sector_polar(CFG)
    assert pol.shape == (225, 2)
    for s in (0, 7, 112, 224):
        assert polar_to_sector(pol[s, 0], pol[s, 1], CFG) == s


def test_sector_mask_hand_made_room() -> None:
    # a wall 2 m ahead across the whole front half; open behind
    ang = CFG.angles()
    r = np.full(1080, np.inf, np.float32)
    front = np.abs(ang) < math.pi / 2 - 0.2
    r[front] = (2.0 / np.cos(ang[front])).astype(np.float32)
    r[r > 6] = np.inf
    mask = sector_mask(r, CFG)
    pol = sector_polar(CFG)
    x = pol[:, 0] * np.cos(pol[:, 1])
    assert not mask[
        (x > 2.0 - CFG.robot_radius - CFG.sector_margin) & (np.abs(pol[:, 1]) < 1.0)
    ].any()
    assert mask[(x < 1.0) & (x > -1.0) & (pol[:, 0] < 1.5)].any()
    assert mask[np.abs(pol[:, 1]) > 2.6].sum() > 10  # behind is free
    # unknown beams block what lies behind them
    r2 = np.full(1080, np.nan, np.float32)
    assert not sector_mask(r2, CFG).any()


def test_lomap_history_keeps_the_last_four_newest_first() -> None:
    h = LoMapHistory(4)
    with pytest.raises(ValueError):
        h.stack()
    maps = [np.full((4, 4), k, np.uint8) for k in range(6)]
    st = h.push(maps[0])
    assert st.shape == (4, 4, 4) and (st == 0).all()
    for k in range(1, 6):
        st = h.push(maps[k])
    assert [int(st[i, 0, 0]) for i in range(4)] == [5, 4, 3, 2]


def _clear_path_by_definition(
    lomap: np.ndarray, d: float, th: float, cfg: PerceptionConfig
) -> bool:
    """The last-leg test sample by sample: each sample on the map, free, with no occupied cell
    in the square of the robot radius around it."""
    res, n = cfg.lomap_resolution, lomap.shape[0]
    rad = int(math.ceil(cfg.robot_radius / res))
    steps = int(math.ceil(d / (res * cfg.lomap_step))) + 1
    for k in range(steps + 1):
        t = d * k / steps
        i = int(math.floor(math.cos(th) * t / res + n / 2.0))
        j = int(math.floor(math.sin(th) * t / res + n / 2.0))
        if not (0 <= i < n and 0 <= j < n) or lomap[i, j] != FREE:
            return False
        if (lomap[max(0, i - rad) : i + rad + 1, max(0, j - rad) : j + rad + 1] == OCCUPIED).any():
            return False
    return True


def test_clear_path_equals_its_definition() -> None:
    """The vectorized last-leg test answers as testing each sample in turn, on random maps of
    obstacles and unknown cells, lines of every bearing and length (some leave the map)."""
    cfg = PerceptionConfig()
    n = cfg.lomap_size
    rng = np.random.default_rng(5)
    clear = 0
    for _ in range(600):
        m = np.where(rng.random((n, n)) < rng.uniform(0, 0.03), OCCUPIED, FREE).astype(np.uint8)
        m[rng.random((n, n)) < rng.uniform(0, 0.05)] = UNKNOWN
        d, th = float(rng.uniform(0, 8)), float(rng.uniform(-math.pi, math.pi))
        want = _clear_path_by_definition(m, d, th, cfg)
        assert lomap_clear_path(m, d, th, cfg) == want, (d, th)
        clear += want
    assert 50 < clear < 550
