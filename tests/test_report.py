"""zenav report: the matrix on a user's scenario file, serial and parallel runs agree, the
results region is rewritten in place, and the path figure is drawn."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import yaml

from zenav.eval.report import ReportConfig, cells, path_figure, report

ROOM = {
    "name": "myroom",
    "bounds": [0, 0, 8, 6],
    "walls": [[[0, 0], [8, 0], [8, 6], [0, 6], [0, 0]]],
    "boxes": [{"center": [4, 3], "size": [1.0, 1.0]}],
    "tasks": [{"start_region": [0.5, 0.5, 2.0, 5.5], "goal_region": [6, 0.5, 7.5, 5.5]}],
}


def small_cfg(tmp: Path) -> ReportConfig:
    return dataclasses.replace(
        ReportConfig(),
        static_policies=["dwa", "oracle-cpo"],
        records=str(tmp / "records"),
        figures=str(tmp / "figures"),
        results=str(tmp / "results.md"),
    )


def test_report_on_a_user_scenario_serial_equals_parallel(tmp_path: Path):
    scen = tmp_path / "myroom.yaml"
    scen.write_text(yaml.safe_dump(ROOM))
    cfg = small_cfg(tmp_path)
    assert [c.label for c in cells(cfg, 2, str(scen))] == ["myroom dwa", "myroom oracle-cpo"]
    (tmp_path / "results.md").write_text(
        "# Results\n\nkept\n\n<!-- report -->\nold\n<!-- /report -->\ntail\n"
    )
    serial = report(cfg, episodes=2, scenario=str(scen), figures=False, progress=False)
    text = (tmp_path / "results.md").read_text()
    assert "kept" in text and "tail" in text and "old" not in text and "| myroom dwa |" in text
    par_cfg = dataclasses.replace(cfg, records=str(tmp_path / "records2"))
    parallel = report(
        par_cfg,
        episodes=2,
        scenario=str(scen),
        workers=2,
        figures=False,
        progress=False,
        write=False,
    )
    for k in serial:
        for m in ("SR", "SRN", "CT", "SPL", "SNT"):
            assert serial[k][m] == parallel[k][m], (k, m)
    assert serial["myroom oracle-cpo"]["SR"] == 100  # the map-based upper bound gets there


def test_path_figure(tmp_path: Path):
    scen = tmp_path / "myroom.yaml"
    scen.write_text(yaml.safe_dump(ROOM))
    out = path_figure(str(scen), ["dwa"], 3, tmp_path / "p.png")
    assert out.stat().st_size > 10_000


def test_report_on_local_ray_matches_serial(tmp_path: Path):
    scen = tmp_path / "myroom.yaml"
    scen.write_text(yaml.safe_dump(ROOM))
    cfg = dataclasses.replace(small_cfg(tmp_path), static_policies=["dwa"])
    serial = report(cfg, episodes=2, scenario=str(scen), figures=False, progress=False, write=False)
    ray_cfg = dataclasses.replace(cfg, records=str(tmp_path / "ray_records"))
    on_ray = report(
        ray_cfg,
        episodes=2,
        scenario=str(scen),
        workers=2,
        ray_address="local",
        figures=False,
        progress=False,
        write=False,
    )
    assert serial.keys() == on_ray.keys()
    for k in serial:
        for m in ("SR", "SRN", "CT", "SPL", "SNT"):
            assert serial[k][m] == on_ray[k][m], (k, m)
