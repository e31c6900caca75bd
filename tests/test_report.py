"""zenav report: the matrix on a user's scenario file, serial and parallel runs agree, the
results region is rewritten in place, and the path figure is drawn."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import yaml

from zenav.eval.report import (
    Claim,
    ReportConfig,
    cells,
    claims_table,
    markdown,
    paired_test,
    path_figure,
    rate_against,
    report,
)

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


def blank(**figures: float) -> dict[str, float]:
    """A cell's summary with every metric 0 but those given."""
    return {**dict.fromkeys(("SR", "SRN", "CT", "SPL", "SNT"), 0.0), **figures}


def office2_cfg(tmp: Path) -> ReportConfig:
    """office2 with HRL (also with the filter) and DWA: a row with the paper's figures beside
    it, one with the filter, one the paper has none for."""
    return dataclasses.replace(
        small_cfg(tmp),
        static_scenarios=["office2"],
        static_policies=["hrl", "dwa"],
        static_safety=["hrl"],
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
        assert serial[k]["intervals"] == parallel[k]["intervals"], k  # seeded: the same
    assert serial["myroom oracle-cpo"]["SR"] == 100  # the map-based upper bound gets there
    # each rate with its interval in brackets, and the header says which intervals
    assert "Wilson's score interval for SR and SRN" in text
    row = next(ln for ln in text.splitlines() if ln.startswith("| myroom oracle-cpo |"))
    lo, hi = serial["myroom oracle-cpo"]["intervals"]["SR"]
    assert hi == 100.0 and lo < 100.0 and f"| 100 ({lo:.0f}–100) |" in row


def test_static_scenes_take_the_configured_lidar_noise(tmp_path: Path):
    """static_lidar_noise reaches every static cell's spec (and so its records' key) and the
    section's heading; the other sections keep the sim's."""
    cfg = dataclasses.replace(small_cfg(tmp_path), static_lidar_noise=0.01)
    todo = cells(cfg, 2)
    assert {c.spec.lidar_noise for c in todo if c.section == "static"} == {0.01}
    assert {c.spec.lidar_noise for c in todo if c.section != "static"} == {None}
    plain = cells(small_cfg(tmp_path), 2)
    assert todo[0].spec.key() != plain[0].spec.key()
    res = {c.label: blank(episodes=2) for c in todo}
    assert "### Static scenes (`--seed 1000 --lidar-noise 0.01`)" in markdown(cfg, todo, res, "x")


def test_test_site_runs_the_configured_policies_with_the_filter_too(tmp_path: Path):
    """dynamic_safety: those presets get a second cell per crowd size with the safety filter;
    the paper's figures stand beside the policies alone only."""
    cfg = dataclasses.replace(
        small_cfg(tmp_path), dynamic_peds=[5], dynamic_policies=["cpo", "dwa"]
    )
    cfg = dataclasses.replace(cfg, dynamic_safety=["cpo"])
    dyn = [c for c in cells(cfg, 2) if c.section == "dynamic"]
    assert [(c.label, c.spec.safety) for c in dyn] == [
        ("site30 peds=5 cpo", False),
        ("site30 peds=5 cpo +safety", True),
        ("site30 peds=5 dwa", False),
    ]
    res = {c.label: blank(episodes=2) for c in dyn}
    md = markdown(cfg, dyn, res, "x").splitlines()
    paper = "100 / 100 / 0 |"
    assert [ln.startswith("| site30 peds=5 cpo |") for ln in md if ln.endswith(paper)] == [True]
    assert "(and cpo with the safety filter)" in "\n".join(md)


def test_static_scenes_run_the_configured_policies_with_the_filter_too(tmp_path: Path):
    """static_safety: those presets get a second cell per scene with the safety filter, in the
    records apart from the first; the paper's figures stand beside the runs without it."""
    cfg = office2_cfg(tmp_path)
    st = [c for c in cells(cfg, 2) if c.section == "static"]
    assert [(c.label, c.spec.safety) for c in st] == [
        ("office2 hrl", False),
        ("office2 hrl +safety", True),
        ("office2 dwa", False),
    ]
    assert st[0].spec.key() != st[1].spec.key()
    res = {c.label: blank(episodes=2) for c in st}
    md = markdown(cfg, st, res, "x").splitlines()
    paper = "| 100 / 83 / 3.37 / 91.77 / 73.19 |"
    assert [ln.startswith("| office2 hrl |") for ln in md if ln.endswith(paper)] == [True]
    assert "(and hrl with the safety filter, as the default graph runs it)" in "\n".join(md)


def test_path_figure(tmp_path: Path):
    scen = tmp_path / "myroom.yaml"
    scen.write_text(yaml.safe_dump(ROOM))
    out = path_figure(str(scen), ["dwa"], 3, tmp_path / "p.png")
    assert out.stat().st_size > 10_000


def test_path_figure_draws_each_stack_without_and_with_the_filter(tmp_path: Path, monkeypatch):
    """The restaurant's figure: the same seeded episode without the filter, then with it, the
    pedestrians at the speed asked for."""
    import zenav.eval.runner as runner
    import zenav.sim.world as world

    stacks, speeds = [], []
    make_stack, reset = runner.make_stack, world.FastWorld.reset

    def spy_stack(hl, ll, safety=False, **k):  # type: ignore[no-untyped-def]
        stacks.append((ll, safety))
        return make_stack(hl, ll, safety, **k)

    def spy_reset(self, *a, **k):  # type: ignore[no-untyped-def]
        speeds.append(k.get("ped_speed"))
        return reset(self, *a, **k)

    monkeypatch.setattr(runner, "make_stack", spy_stack)
    monkeypatch.setattr(world.FastWorld, "reset", spy_reset)
    scen = tmp_path / "myroom.yaml"
    scen.write_text(yaml.safe_dump({**ROOM, "pedestrians": {"count": 3, "mode": "random"}}))
    out = path_figure(
        str(scen), ["dwa"], 3, tmp_path / "p.png", ped_speed=0.5, safety=(False, True)
    )
    assert stacks == [("dwa", False), ("dwa", True)]
    assert speeds == [0.5, 0.5]
    assert out.stat().st_size > 10_000


def test_report_on_generated_maps_names_its_files_safely(tmp_path: Path):
    """A generated scene (GENERATOR:SEED, a new map per episode) runs like a file; its records
    and path figure get file-name-safe names."""
    cfg = dataclasses.replace(small_cfg(tmp_path), static_policies=["cpo"])
    res = report(cfg, episodes=2, scenario="procedural:4000000", progress=False, write=False)
    assert res["procedural:4000000 cpo"]["episodes"] == 2
    assert (tmp_path / "records" / "procedural_4000000_cpo.jsonl").exists()
    assert (tmp_path / "figures" / "paths_procedural_4000000.png").stat().st_size > 10_000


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


def test_report_workers_exit_when_the_report_is_killed(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """A report killed outright (SIGKILL: no cleanup runs) leaves no pool worker behind."""
    import os
    import signal
    import subprocess
    import sys
    import time

    script = tmp_path / "parent.py"
    script.write_text(
        "import os, time\n"
        "from zenav.eval.report import worker_pool\n"
        "if __name__ == '__main__':\n"
        "    pool = worker_pool(1)\n"
        "    print(pool.submit(os.getpid).result(), flush=True)\n"
        "    pool.submit(time.sleep, 600)\n"
        "    time.sleep(600)\n"
    )
    p = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    assert p.stdout is not None
    worker = int(p.stdout.readline())
    os.kill(p.pid, signal.SIGKILL)
    p.wait()
    p.stdout.close()
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline:
        try:
            os.kill(worker, 0)
        except ProcessLookupError:
            break
        with open(f"/proc/{worker}/stat") as f:  # reaped by init, or a zombie: gone either way
            if f.read().rsplit(")", 1)[1].split()[0] == "Z":
                break
        time.sleep(0.1)
    else:
        os.kill(worker, signal.SIGKILL)
        raise AssertionError("the pool worker outlived the killed report")


def test_models_table_names_each_shipped_models_role() -> None:
    from zenav.config import ROOT
    from zenav.eval.report import models_table

    rows = {
        r.split("|")[1].strip(): r.split("|")[2].strip()
        for r in models_table(ROOT / "models").splitlines()[2:]
    }
    assert rows["`lowlevel_cpo.safetensors`"] == "**default**"
    assert rows["`lowlevel_ppo.safetensors`"] == "**default**"
    assert rows["`lowlevel_cpo_berth.safetensors`"] == "**default** among moving objects"
    assert rows["`lowlevel_cpo_v1.safetensors`"] == "kept"


def test_a_rate_short_of_the_papers_is_tested_by_hand() -> None:
    """Fisher's exact test, one-sided: 95 of 100 against the paper's 100 of 100 leaves all 5
    failures of the 195 + 5 episodes on our side with probability 100 x 99 x 98 x 97 x 96 /
    (200 x 199 x 198 x 197 x 196); a rate not below the paper's is not tested."""
    by_hand = (100 * 99 * 98 * 97 * 96) / (200 * 199 * 198 * 197 * 196)
    assert math.isclose(rate_against(95.0, 100, 100.0, 100), by_hand, rel_tol=1e-9)
    assert rate_against(97.0, 100, 97.0, 100) == 1.0 and rate_against(99.0, 100, 97.0, 100) == 1.0
    # the same gap on ten times the episodes is far less likely by chance
    assert rate_against(93.0, 1000, 95.0, 1000) < rate_against(93.0, 100, 95.0, 100)


def test_the_comparison_with_the_paper_reads_each_gap(tmp_path: Path):
    """Every cell whose stack has a paper row gets a line, those with the filter beside the
    same stack's; a rate at or above the paper's is matched, one below it short (by more than
    chance or within it)."""
    cfg = office2_cfg(tmp_path)
    st = [c for c in cells(cfg, 100) if c.section == "static"]
    res = {
        "office2 hrl": blank(SR=90.0, SRN=80.0, episodes=100),  # paper 100 / 83
        "office2 hrl +safety": blank(SR=100.0, SRN=95.0, episodes=100),
        "office2 dwa": blank(SR=50.0, SRN=50.0, episodes=100),  # no paper row
    }
    md = markdown(cfg, st, res, "x")
    table = md[md.index("### Against the paper") :].splitlines()
    assert [ln.split(" | ")[0] for ln in table if ln.startswith("| office2")] == [
        "| office2 hrl",
        "| office2 hrl +safety",
    ]
    hrl = next(ln for ln in table if ln.startswith("| office2 hrl |"))
    assert "SR short (p = " in hrl and "SRN short within chance" in hrl
    assert next(ln for ln in table if ln.startswith("| office2 hrl +safety |")).endswith(
        "| matched or beaten |"
    )


def test_a_claim_is_tested_on_paired_episodes_by_hand() -> None:
    """SR: the exact McNemar test, the episodes only one cell succeeds in as coin flips (5 of
    5 for the first: 1 / 2^5); SRN counts a success with a contact as none; CT: Wilcoxon's
    signed-rank test, every one of ten episodes with fewer collisions by distinct amounts
    being the exact test's most extreme of 2^10 sign patterns."""
    win = {"success": [True] * 8, "collisions": [0] * 8}
    lose = {"success": [True] * 3 + [False] * 5, "collisions": [0] * 8}
    assert math.isclose(paired_test(win, lose, "SR"), 1 / 32)
    assert paired_test(win, win, "SR") == 1.0 and paired_test(lose, win, "SR") == 1.0
    touched = {"success": [True] * 8, "collisions": [1] * 8}  # every success with a contact
    assert paired_test(touched, lose, "SR") == 1 / 32 and paired_test(touched, lose, "SRN") == 1.0
    few = {"success": [True] * 10, "collisions": [0] * 10}
    many = {"success": [True] * 10, "collisions": list(range(1, 11))}
    assert math.isclose(paired_test(few, many, "CT"), 1 / 1024)
    assert paired_test(few, few, "CT") == 1.0


def test_the_claims_table_reads_each_claim_and_skips_cells_not_run() -> None:
    """A claim whose two cells carry their outcomes gets a row read at the report's alpha; one
    whose cells did not run (or carry no outcomes) is left out."""
    cfg = dataclasses.replace(
        ReportConfig(),
        claims=[
            Claim("the first beats the second", "a", "b", "SR"),
            Claim("about cells not run", "a", "missing", "CT"),
        ],
    )
    base = dict.fromkeys(("SR", "SRN", "CT", "SPL", "SNT"), 0.0)
    res = {
        "a": {**base, "SR": 100.0, "outcomes": {"success": [True] * 6, "collisions": [0] * 6}},
        "b": {**base, "SR": 0.0, "outcomes": {"success": [False] * 6, "collisions": [0] * 6}},
    }
    rows = [
        ln for ln in claims_table(cfg, res) if ln.startswith("| the") or ln.startswith("| about")
    ]
    assert rows == [
        "| the first beats the second | a against b | SR 100 against 0 | McNemar, exact | 0.016 "
        "| shown |"
    ]
    assert claims_table(dataclasses.replace(cfg, claims=cfg.claims[1:]), res) == []


def test_a_claim_naming_no_cell_is_refused_before_any_episode(tmp_path: Path) -> None:
    """A typo in a claim's cell label stops the report at once, naming the claim and the
    cells there are, instead of leaving the claim out of the tables after an hour's run."""
    import pytest

    from zenav.errors import ConfigError

    cfg = dataclasses.replace(
        office2_cfg(tmp_path), claims=[Claim("typo", "office2 hrl", "office2 hlr", "SR")]
    )
    with pytest.raises(ConfigError, match=r"claims\[0\]\.than.*'office2 hlr'.*office2 dwa"):
        report(cfg, episodes=1, figures=False, progress=False, write=False)
