"""The demo's launch settings (the demo itself runs end to end in acceptance check 03)."""

from __future__ import annotations

import dataclasses

import pytest
import yaml

from zenav.config import ROOT
from zenav.demo import DemoConfig, node_args
from zenav.launch.graph import load_graph


@pytest.mark.parametrize("speedup", [1.0, 4.0])
def test_demo_runs_every_service_in_real_time_with_the_planners_put_off_per_tick(
    speedup: float,
) -> None:
    graph = load_graph(ROOT / "launch/sim.yaml")
    cfg = dataclasses.replace(DemoConfig(), speedup=speedup, scenario="restaurant", seed=7)
    args = node_args(graph, cfg)
    sim = args["sim"]
    assert "mode=realtime" in sim and "scenario=restaurant" in sim and f"speedup={speedup}" in sim
    for node in graph.nodes:
        if node.id not in ("perception", "highlevel", "lowlevel", "safety"):
            continue
        assert args[node.id][:2] == ["--set", "mode=realtime"], node.id
        if node.id in ("perception", "highlevel"):
            own = yaml.safe_load((ROOT / node.config).read_text())["realtime_defer_s"]
            assert own > 0.0  # shipped: the control path first
            # wall time per tick shrinks with the sim's speed-up, and so does the put-off
            assert args[node.id][-1] == f"realtime_defer_s={own / speedup}"


def test_demo_refuses_a_speedup_that_is_not_positive() -> None:
    with pytest.raises(ValueError, match="speedup"):
        DemoConfig(speedup=0.0)
