"""``zenav bench safety`` on a few scans: the real filter on a rendered crowd."""

from __future__ import annotations

from zenav.bench import SafetyBenchConfig, bench_safety


def test_bench_safety_times_the_filter_and_its_halves_on_a_tracked_crowd() -> None:
    cfg = SafetyBenchConfig(pedestrians=6, crowd_inner=1.0, crowd_radius=3.0, steps=12, warmup=5)
    res, md = bench_safety(cfg)
    ms = res["safety_ms"]
    for part in ("filter", "scan_half", "command_half", "forward_sim"):
        assert 0.0 < ms[part]["min"] <= ms[part]["median"] <= ms[part]["p99"], part
    # each scan's whole is its two halves: neither half can take longer than the whole
    assert ms["scan_half"]["min"] <= ms["filter"]["min"]
    assert ms["command_half"]["min"] <= ms["filter"]["min"]
    assert res["tracks_mean"] > 0.0, "a crowd walked around the robot and nothing was tracked"
    assert 0 <= res["evading_scans"] <= cfg.steps
    assert "the command's half" in md and "target <= 1 ms" in md
