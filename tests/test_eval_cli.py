"""Evaluation harness and CLI: records resume, summaries carry the paper's keys."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from zenav.eval.runner import EvalSpec, evaluate
from zenav.sim.world import FastWorld, SimConfig
from zenav.worlds.scenario import load_scenario


def test_interrupted_evaluation_resumes(tmp_path: Path) -> None:
    rec = tmp_path / "r.jsonl"
    spec = EvalSpec("home1", "direct", "dwa", 2, seed=5, task=1)
    _, e1 = evaluate(spec, rec, progress=False)
    assert len(rec.read_text().splitlines()) == 2
    with rec.open("a") as f:
        f.write('{"run": "torn li')  # an interrupted write
    s2, e2 = evaluate(EvalSpec("home1", "direct", "dwa", 3, seed=5, task=1), rec, progress=False)
    lines = [
        ln
        for ln in rec.read_text().splitlines()
        if ln.startswith('{"run": "') and ln.endswith("}}")
    ]
    assert len(lines) == 3  # two reused, one new
    assert e2[:2] == e1 and s2["episodes"] == 3
    other = evaluate(EvalSpec("home1", "direct", "dwa", 1, seed=6, task=1), rec, progress=False)[1]
    assert other[0].seed == 6  # a different run does not reuse those records


def test_records_of_retrained_weights_are_not_reused(tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """The records' key covers the weights a stack loads: retraining a model (new bytes at
    the same path) gives a new key, while a classical stack's key ignores the model files."""
    import dataclasses
    import shutil

    from zenav.config import ROOT
    from zenav.eval import runner

    model = tmp_path / "cpo.safetensors"
    shutil.copy(ROOT / "models/lowlevel_cpo.safetensors", model)
    base = runner.load_lowlevel_config()
    monkeypatch.setattr(
        runner,
        "load_lowlevel_config",
        lambda: dataclasses.replace(base, models={**base.models, "cpo": str(model)}),
    )
    learned, classical = (
        EvalSpec("home1", "direct", "cpo", 1, 5),
        EvalSpec("home1", "direct", "dwa", 1, 5),
    )
    k1, c1 = learned.key(), classical.key()
    model.write_bytes(model.read_bytes() + b"retrained")
    assert learned.key() != k1
    assert classical.key() == c1
    # the crowd model (config/lowlevel.yaml's crowd:) counts as well, and only when named
    crowd = tmp_path / "crowd.safetensors"
    shutil.copy(ROOT / "models/lowlevel_cpo_berth.safetensors", crowd)
    with_crowd = dataclasses.replace(
        base,
        models={**base.models, "cpo": str(model)},
        crowd=dataclasses.replace(base.crowd, models={"cpo": str(crowd)}),
    )
    monkeypatch.setattr(runner, "load_lowlevel_config", lambda: with_crowd)
    k2 = learned.key()
    crowd.write_bytes(crowd.read_bytes() + b"retrained")
    assert learned.key() != k2 and classical.key() == c1
    alone = dataclasses.replace(with_crowd, crowd=dataclasses.replace(base.crowd, models={}))
    monkeypatch.setattr(runner, "load_lowlevel_config", lambda: alone)
    assert "lowlevel_crowd" not in learned.weights() and learned.key() != k2


def test_records_key_follows_the_scenario_file(tmp_path: Path) -> None:
    """A scenario edited under the same name is a new run: its old records are not reused."""
    from zenav.config import ROOT

    scen = tmp_path / "mine.yaml"
    scen.write_text((ROOT / "config/scenarios/home1.yaml").read_text())
    spec = EvalSpec(str(scen), "direct", "dwa", 1, 5)
    k1 = spec.key()
    assert spec.key() == k1
    scen.write_text(scen.read_text().replace("radius: 0.3}", "radius: 0.35}", 1))
    assert spec.key() != k1


def test_records_key_follows_the_safety_filter_settings(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """Records made with the filter set otherwise are a new run; without the filter its
    settings do not matter."""
    import dataclasses

    import zenav.eval.runner as runner

    on, off = (
        EvalSpec("home1", "direct", "dwa", 1, 5, safety=True),
        EvalSpec("home1", "direct", "dwa", 1, 5),
    )
    k_on, k_off = on.key(), off.key()
    shipped = runner.load_safety_config()
    retuned = dataclasses.replace(shipped, moving_margin=shipped.moving_margin + 0.1)
    monkeypatch.setattr(runner, "load_safety_config", lambda *a: retuned)
    assert on.key() != k_on and off.key() == k_off


def test_records_key_follows_the_dwa_settings(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """DWA retuned (its detour here) is a new run of a DWA stack and of a learned one whose
    watchdog hands over to it, and of no other."""
    import dataclasses

    import zenav.eval.runner as runner

    dwa, alone, watched = (
        EvalSpec("home1", "direct", "dwa", 1, 5),
        EvalSpec("home1", "direct", "cpo", 1, 5, watchdog=False),
        EvalSpec("home1", "direct", "cpo", 1, 5, watchdog=True),
    )
    k_dwa, k_alone, k_watched = dwa.key(), alone.key(), watched.key()
    base = runner.load_lowlevel_config()
    off = dataclasses.replace(base.dwa, detour=dataclasses.replace(base.dwa.detour, enabled=False))
    monkeypatch.setattr(runner, "load_lowlevel_config", lambda: dataclasses.replace(base, dwa=off))
    assert dwa.key() != k_dwa and watched.key() != k_watched
    assert alone.key() == k_alone, "the learned policy alone never runs DWA"


def test_records_key_follows_every_setting_an_episode_depends_on(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """A time limit, a pedestrian model or a sub-goal rule since changed is a new run; the
    summary's own settings (its intervals, recomputed from the records) are not."""
    import dataclasses

    import zenav.eval.runner as runner

    spec = EvalSpec("home1", "ddqn", "cpo", 1, 5)
    k = spec.key()
    ecfg, sim, hl = (
        runner.load_eval_config(),
        runner.load_sim_config(),
        runner.load_highlevel_config(),
    )
    changed = {
        "load_eval_config": lambda *a: dataclasses.replace(ecfg, time_limit_factor=5.0),
        "load_sim_config": lambda *a: dataclasses.replace(
            sim, pedestrians=dataclasses.replace(sim.pedestrians, V0=3.0)
        ),
        "load_highlevel_config": lambda *a: dataclasses.replace(hl, forced_update_s=20.0),
    }
    for name, load in changed.items():
        with monkeypatch.context() as m:
            m.setattr(runner, name, load)
            assert spec.key() != k, name
    assert spec.key() == k
    monkeypatch.setattr(
        runner,
        "load_eval_config",
        lambda *a: dataclasses.replace(ecfg, interval_level=0.9, bootstrap_seed=3),
    )
    assert spec.key() == k


def test_eval_cli_writes_the_summary(tmp_path: Path) -> None:
    out = tmp_path / "s.json"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "zenav.cli",
            "eval",
            "--scenario",
            "home1",
            "--policy",
            "dwa",
            "--episodes",
            "2",
            "--seed",
            "1",
            "--json",
            str(out),
            "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    d = json.loads(out.read_text())
    assert {"SR", "SRN", "CT", "SPL", "SNT", "episodes"} <= set(d) and d["episodes"] == 2
    assert "| home1 dwa |" in r.stdout


def test_scenario_cli(tmp_path: Path) -> None:
    png = tmp_path / "h.png"
    r = subprocess.run(
        [sys.executable, "-m", "zenav.cli", "scenario", "show", "home2", "--out", str(png)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0 and png.stat().st_size > 1000
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nbounds: [0, 0, 5]\nwalls: []\n")
    r = subprocess.run(
        [sys.executable, "-m", "zenav.cli", "scenario", "check", str(bad)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and str(bad) in r.stderr and "bounds" in r.stderr


def test_lidar_noise_and_dropout_are_configurable_and_seeded() -> None:
    sc = load_scenario("home1")
    clean = FastWorld(sc, SimConfig())
    noisy = FastWorld(sc, SimConfig(lidar_noise_std=0.02, lidar_dropout=0.1))
    for w in (clean, noisy):
        w.reset(3, task=0)
    a, b = clean.scan(), noisy.scan()
    assert not np.isnan(a).any()
    drop = np.isnan(b).mean()
    assert 0.05 < drop < 0.15
    both = np.isfinite(a) & np.isfinite(b)
    assert 0.01 < np.std(a[both] - b[both]) < 0.03
    again = FastWorld(sc, SimConfig(lidar_noise_std=0.02, lidar_dropout=0.1))
    again.reset(3, task=0)
    assert np.array_equal(again.scan(), b, equal_nan=True)


def test_cli_presets_are_the_runners():
    from zenav.cli import PRESET_HELP
    from zenav.eval.runner import PRESETS

    assert set(PRESET_HELP) == set(PRESETS)


def test_a_model_file_runs_instead_of_the_configured_one(tmp_path: Path) -> None:
    """--lowlevel-model / --highlevel-model: the stack loads that file, the records' key and
    the summary say so, and what cannot honour it refuses instead of running other weights."""
    import pytest

    from zenav.config import project_path
    from zenav.errors import ConfigError
    from zenav.eval.runner import make_stack

    kept = "models/lowlevel_cpo_indoor.safetensors"
    stack = make_stack("direct", "cpo", lowlevel_model=kept)
    assert stack.lowlevel.path == project_path(kept)  # type: ignore[attr-defined]
    with pytest.raises(ConfigError, match="learned motion policy"):
        make_stack("direct", "dwa", lowlevel_model=kept)
    with pytest.raises(ConfigError, match="ddqn"):
        make_stack("direct", "cpo", highlevel_model="models/highlevel_ddqn.safetensors")
    plain = EvalSpec("home1", "direct", "cpo", 1, seed=5, task=1)
    other = EvalSpec("home1", "direct", "cpo", 1, seed=5, task=1, lowlevel_model=kept)
    assert plain.key() != other.key()
    s_plain, _ = evaluate(plain, tmp_path / "r.jsonl", progress=False)
    s_other, _ = evaluate(other, tmp_path / "r.jsonl", progress=False)
    assert s_other["lowlevel_model"] == kept and "lowlevel_model" not in s_plain
    assert s_other["weights"]["lowlevel"] != s_plain["weights"]["lowlevel"]
    assert len((tmp_path / "r.jsonl").read_text().splitlines()) == 2  # neither reused the other's
    with pytest.raises(ConfigError, match="--graph"):
        evaluate(
            EvalSpec("home1", "direct", "cpo", 1, seed=5, graph=True, lowlevel_model=kept),
            progress=False,
        )


def test_the_crowd_model_can_be_named_or_dropped(tmp_path: Path) -> None:
    """--crowd-model FILE runs that crowd model in the switch, none runs the one model
    throughout; the records' key and the summary say which; a classical policy refuses."""
    import pytest

    from zenav.config import project_path
    from zenav.errors import ConfigError
    from zenav.eval.runner import make_stack
    from zenav.policy.lowlevel import LearnedPolicy

    kept = "models/lowlevel_cpo_movers.safetensors"
    shipped = make_stack("direct", "cpo").lowlevel
    named = make_stack("direct", "cpo", crowd_model=kept).lowlevel
    alone = make_stack("direct", "cpo", crowd_model="none").lowlevel
    assert isinstance(shipped, LearnedPolicy) and shipped.crowd is not None
    assert isinstance(named, LearnedPolicy) and named.crowd_path == project_path(kept)
    assert isinstance(alone, LearnedPolicy) and alone.crowd is None
    with pytest.raises(ConfigError, match="learned motion policy"):
        make_stack("direct", "dwa", crowd_model=kept)
    specs = [
        EvalSpec("home1", "direct", "cpo", 1, seed=5, task=1, crowd_model=c)
        for c in ("", kept, "none")
    ]
    assert len({s.key() for s in specs}) == 3
    assert "lowlevel_crowd" not in specs[2].weights()
    summary, _ = evaluate(specs[2], tmp_path / "r.jsonl", progress=False)
    assert summary["crowd_model"] == "none"
    # the lowlevel service joins the scan when a crowd model, the model's mover flags or the
    # progress watchdog's DWA need it
    import dataclasses

    from zenav.policy.lowlevel import load_lowlevel_config, reads_scan, with_policy
    from zenav.policy.watchdog import WatchdogConfig

    shipped = load_lowlevel_config()
    base = dataclasses.replace(shipped, watchdog=WatchdogConfig())
    watched = dataclasses.replace(shipped, watchdog=WatchdogConfig(enabled=True))
    assert not reads_scan(with_policy(base, "cpo", crowd_model="none"))
    assert reads_scan(with_policy(watched, "cpo", crowd_model="none"))
    assert reads_scan(with_policy(base, "cpo", kept, crowd_model="none"))
    assert reads_scan(with_policy(base, "cpo"))


def test_a_tie_margin_is_the_runs_own_and_keys_its_records(tmp_path: Path) -> None:
    """--tie-margin: the stack's sub-goal policy gets the tie break, the records' key and the
    summary say so, a negative one and --graph refuse."""
    import pytest

    from zenav.errors import ConfigError
    from zenav.eval.runner import make_stack
    from zenav.planning.highlevel import load_highlevel_config
    from zenav.planning.local import LocalTieBreak

    stack = make_stack("ddqn", "cpo", tie_margin=1.0)
    assert isinstance(stack.highlevel.policy.tie_break, LocalTieBreak)  # type: ignore[attr-defined]
    untied = make_stack("ddqn", "cpo", tie_margin=0.0).highlevel.policy
    assert untied.tie_break is None  # type: ignore[attr-defined]
    with pytest.raises(ConfigError, match="tie_margin"):
        make_stack("ddqn", "cpo", tie_margin=-1.0)
    plain = EvalSpec("home1", "ddqn", "cpo", 1, seed=5, task=1)
    tied = EvalSpec("home1", "ddqn", "cpo", 1, seed=5, task=1, tie_margin=1.0)
    configured = load_highlevel_config().tie_margin
    assert plain.key() != tied.key() or configured == 1.0
    # the key is the margin the run has, given or configured
    same = EvalSpec("home1", "ddqn", "cpo", 1, seed=5, task=1, tie_margin=configured)
    assert same.key() == plain.key()
    summary, _ = evaluate(tied, tmp_path / "r.jsonl", progress=False)
    assert summary["tie_margin"] == 1.0
    with pytest.raises(ConfigError, match="--tie-margin"):
        evaluate(
            EvalSpec("home1", "ddqn", "cpo", 1, seed=5, graph=True, tie_margin=1.0),
            progress=False,
        )


def test_a_generated_scenario_runs_a_new_map_every_episode(tmp_path: Path) -> None:
    """``procedural:S`` evaluates episode i on map S + i: the second episode of a run is the
    first of a run on the next map with the next seed (its record, but for the index)."""
    from zenav.eval.runner import evaluate

    _, two = evaluate(EvalSpec("procedural:3000000", "direct", "cpo", 2, 5), progress=False)
    _, one = evaluate(EvalSpec("procedural:3000001", "direct", "cpo", 1, 6), progress=False)
    assert two[0].start != two[1].start
    a, b = two[1].to_dict(), one[0].to_dict()
    a.pop("index"), b.pop("index")
    assert a == b
