"""The progress watchdog over the learned low level (zenav/policy/watchdog.py): DWA drives
where the policy brings the robot no nearer its sub-goal, then hands back."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scans import circle_ranges

from zenav.errors import ConfigError
from zenav.eval import runner
from zenav.eval.runner import EvalSpec
from zenav.perception.core import Perception, load_perception_config
from zenav.policy.dwa import subgoal_in_odom
from zenav.policy.lowlevel import (
    DWAPolicy,
    LearnedPolicy,
    LowLevelConfig,
    LowLevelObs,
    load_lowlevel_config,
    make_motion_policy,
    reads_scan,
)
from zenav.policy.watchdog import Watchdog, WatchdogConfig
from zenav.sim.robot import load_robot

LEARNED = (0.3, 0.2)  # the learned policy's command in the stubbed ticks
PLANNER = (0.6, -0.4)  # the fallback's


class Planner:
    def __init__(self) -> None:
        self.resets = 0

    def act(self, obs: object) -> tuple[float, float]:
        return PLANNER

    def reset(self) -> None:
        self.resets += 1


def tick(t: float, x: float, goal: tuple[float, float] = (20.0, 0.0)) -> LowLevelObs:
    """A tick at stamp ``t`` [s] with the robot at (x, 0) facing +x, its sub-goal at ``goal``
    (odom frame)."""
    empty = np.zeros(0, np.float32)
    sub = (goal[0] - x, goal[1])
    return LowLevelObs(empty, empty, np.zeros((0, 2)), 0.0, 0.0, sub, (x, 0.0, 0.0), t)


def drive(wd: Watchdog, speed: float, ticks: int, dt: float = 0.5) -> list[bool]:
    """Whether the planner drove each tick, the robot creeping at ``speed`` [m/s]."""
    return [wd.act(tick(k * dt, speed * k * dt), LEARNED) == PLANNER for k in range(ticks)]


def test_a_policy_that_makes_no_progress_hands_over_for_the_hold_then_takes_back() -> None:
    cfg = WatchdogConfig(enabled=True, window_s=8.0, progress_m=0.5, hold_s=10.0)
    wd = Watchdog(cfg, Planner())
    planner = drive(wd, 0.0, 60)  # the robot turning in place
    want = [16 <= k < 36 or k >= 52 for k in range(60)]  # at 8 s for 10 s; again 8 s later
    assert planner == want
    assert wd.handovers == 2


def test_a_policy_that_makes_progress_keeps_charge() -> None:
    wd = Watchdog(WatchdogConfig(enabled=True), Planner())
    assert not any(drive(wd, 0.1, 200))  # 0.8 m in every 8 s: never handed over
    assert wd.handovers == 0
    wd.reset()
    assert any(drive(wd, 0.05, 20))  # 0.4 m in 8 s, short of the 0.5 asked


def test_a_new_subgoal_hands_back_at_once_and_starts_the_count_afresh() -> None:
    planner = Planner()
    wd = Watchdog(WatchdogConfig(enabled=True, window_s=8.0, hold_s=10.0), planner)
    for k in range(20):  # standing still: handed over at 8 s
        wd.act(tick(k * 0.5, 0.0), LEARNED)
    assert wd.act(tick(10.0, 0.0), LEARNED) == PLANNER
    resets = planner.resets
    other = (0.0, 5.0)  # the high level chose another sub-goal
    assert wd.act(tick(10.5, 0.0, other), LEARNED) == LEARNED
    assert planner.resets == resets + 1, "the planner starts afresh for a new sub-goal"
    got = [wd.act(tick(10.5 + k * 0.5, 0.0, other), LEARNED) for k in range(1, 17)]
    assert got[:15] == [LEARNED] * 15 and got[15] == PLANNER  # the next hand-over 8 s on


def test_the_odom_frame_subgoal_is_the_pose_plus_the_robot_frame_offset() -> None:
    gx, gy = subgoal_in_odom((1.0, 2.0, math.pi / 2), (3.0, 1.0))  # 3 ahead (+y), 1 left (-x)
    assert gx == pytest.approx(0.0) and gy == pytest.approx(5.0)


def test_the_reports_rows_with_the_filter_run_it_and_say_so() -> None:
    """Off in the deployed graph (its DWA is slow on the control path); the report's rows
    without the filter are the paper's system, those with it run the watchdog, and the
    static section's title says how they differ from the default graph."""
    from zenav.eval.report import cells, load_report_config, markdown, watchdog_note

    assert not load_lowlevel_config().watchdog.enabled, "the default graph runs without it"
    shipped = load_report_config()
    todo = cells(shipped, 1)
    alone = {c.spec.watchdog for c in todo if not c.spec.safety}
    filtered = {c.spec.watchdog for c in todo if c.spec.safety}
    assert alone == {False}, "the paper's rows: the learned policies alone"
    assert filtered == {True}, "the rows with the filter: the filter and the watchdog"
    assert "off in the rows without the safety filter and on in the rows with it" in (
        watchdog_note(shipped)
    )
    deployed = dataclasses.replace(shipped, safety_watchdog=None)
    assert {c.spec.watchdog for c in cells(deployed, 1) if c.spec.safety} == {None}
    assert "and off in the rows with it" in watchdog_note(deployed)
    res = {
        c.label: {**dict.fromkeys(("SR", "SRN", "CT", "SPL", "SNT"), 0.0), "episodes": 2}
        for c in todo
    }
    for cfg, title in ((shipped, "runs it, with the progress watchdog"), (deployed, "runs it) (")):
        head = markdown(cfg, [c for c in todo if c.label == "office1 hrl"], res, "zenav report")
        assert title in head.split("\n### Static scenes")[1].split("\n")[0]


def test_the_config_is_checked() -> None:
    from zenav.config import from_dict
    from zenav.policy.lowlevel import LowLevelConfig

    shipped = load_lowlevel_config()
    lcfg = dataclasses.replace(
        shipped,
        policy="cpo",
        crowd=dataclasses.replace(shipped.crowd, models={}),
        watchdog=WatchdogConfig(),
    )
    assert not reads_scan(lcfg), "the learned policy alone reads the scan's encoding only"

    assert reads_scan(dataclasses.replace(lcfg, watchdog=WatchdogConfig(enabled=True)))
    with pytest.raises(ConfigError, match="watchdog"):
        from_dict(LowLevelConfig, {"watchdog": {"window_s": 0.0}}, "lowlevel.yaml")


def test_the_learned_policy_sends_dwas_command_while_the_watchdog_has_charge() -> None:
    """The shipped CPO policy behind the watchdog, held before a wall: once handed over, its
    command is the one DWA gives for the same tick; before, its own."""
    base = load_lowlevel_config()
    on = dataclasses.replace(
        base,
        policy="cpo",
        watchdog=WatchdogConfig(enabled=True, window_s=1.0, progress_m=0.5, hold_s=2.0),
    )
    pcfg = load_perception_config()
    policy = make_motion_policy(on, pcfg)
    assert isinstance(policy, LearnedPolicy) and policy.watchdog is not None
    alone = make_motion_policy(dataclasses.replace(on, watchdog=WatchdogConfig()), pcfg)
    rb = load_robot(on.robot)
    # a post ahead, the sub-goal behind it
    ranges = circle_ranges(pcfg.angles(), [(1.2, 0.0, 0.3)], range_max=pcfg.range_max)
    out = Perception(pcfg).process_lidar(ranges, rb)

    def obs(t: float) -> LowLevelObs:
        return LowLevelObs(
            out.ranges, out.pooled, out.points, 0.0, 0.0, (3.0, 0.0), (0.0, 0.0, 0.0), t
        )

    for k in range(10):  # 0.9 s: the policy's own commands
        assert policy.act(obs(k * 0.1)) == alone.act(obs(k * 0.1))
    dwa = DWAPolicy(on, pcfg, rb)
    got = policy.act(obs(1.0))
    assert policy.watchdog.handovers == 1
    assert got == dwa.act(obs(1.0))


def _configured_off(monkeypatch) -> LowLevelConfig:  # type: ignore[no-untyped-def]
    """config/lowlevel.yaml as shipped with its watchdog off, for the runner to read."""
    shipped = runner.load_lowlevel_config()
    off = dataclasses.replace(
        shipped, watchdog=dataclasses.replace(shipped.watchdog, enabled=False)
    )
    monkeypatch.setattr(runner, "load_lowlevel_config", lambda: off)
    return off


def test_records_key_covers_the_watchdog_only_when_it_runs(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    base = _configured_off(monkeypatch)
    learned, classical = (
        EvalSpec("home1", "direct", "cpo", 1, 5),
        EvalSpec("home1", "direct", "dwa", 1, 5),
    )
    k_off, c_off = learned.key(), classical.key()
    keys = []
    for window in (8.0, 6.0):
        cfg = dataclasses.replace(base, watchdog=WatchdogConfig(enabled=True, window_s=window))
        monkeypatch.setattr(runner, "load_lowlevel_config", lambda cfg=cfg: cfg)
        keys.append(learned.key())
        assert classical.key() == c_off, "DWA alone runs no watchdog"
    assert k_off not in keys and keys[0] != keys[1], "a watchdog since retuned is a new run"
    monkeypatch.setattr(
        runner,
        "load_lowlevel_config",
        lambda: dataclasses.replace(base, watchdog=WatchdogConfig(enabled=False, window_s=3.0)),
    )
    assert learned.key() == k_off, "off: the records of the policy alone, as before it existed"


def test_a_run_can_turn_the_watchdog_on_or_off(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """``EvalSpec.watchdog`` / ``zenav eval --watchdog``: the stack runs it as asked, and the
    records' key follows what runs, not how it was asked for."""
    from zenav.eval.runner import make_stack

    base = _configured_off(monkeypatch)
    assert make_stack("direct", "cpo").lowlevel.watchdog is None  # type: ignore[attr-defined]
    on = make_stack("direct", "cpo", watchdog=True).lowlevel
    assert isinstance(on, LearnedPolicy) and on.watchdog is not None
    assert isinstance(make_stack("direct", "dwa", watchdog=True).lowlevel, DWAPolicy)

    def key(lowlevel: str, watchdog: bool | None) -> str:
        return EvalSpec("home1", "direct", lowlevel, 1, 5, watchdog=watchdog).key()

    assert key("cpo", None) == key("cpo", False) != key("cpo", True)
    assert key("dwa", None) == key("dwa", True), "DWA alone runs no watchdog"
    asked = key("cpo", True)
    on = dataclasses.replace(base, watchdog=dataclasses.replace(base.watchdog, enabled=True))
    monkeypatch.setattr(runner, "load_lowlevel_config", lambda: on)
    assert key("cpo", None) == asked, "configured on or asked for: the same run, the same records"


def test_the_watchdog_asked_for_runs_through_the_graph_as_in_one_process(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """``--watchdog on --graph``: the lowlevel service gets it from a settings file of the run's
    own; an office2 episode with the filter in which DWA takes over at the doors reads the same
    through the graph as in one process."""
    from zenav.eval.runner import evaluate

    handovers = []
    act = Watchdog.act

    def counted(self, obs, cmd):  # type: ignore[no-untyped-def]
        got = act(self, obs, cmd)
        handovers.append(self.handovers)
        return got

    monkeypatch.setattr(Watchdog, "act", counted)
    spec = EvalSpec("office2", "ddqn", "cpo", 1, 1023, safety=True, lidar_noise=0.01, watchdog=True)
    inproc = evaluate(spec, progress=False)[1][0]
    assert handovers and handovers[-1] > 0, "DWA never took over"
    graph = evaluate(dataclasses.replace(spec, graph=True), progress=False)[1][0]
    assert (graph.success, graph.collisions, graph.time, graph.subgoals) == (
        inproc.success,
        inproc.collisions,
        inproc.time,
        inproc.subgoals,
    )
    assert abs(graph.path_length - inproc.path_length) < 1e-6


def test_eval_cli_takes_the_watchdog_flag(tmp_path) -> None:  # type: ignore[no-untyped-def]
    import json
    import subprocess
    import sys

    out = tmp_path / "s.json"
    run = subprocess.run(
        [
            *(sys.executable, "-m", "zenav.cli", "eval", "--scenario", "home1"),
            *("--policy", "cpo", "--episodes", "1", "--task", "1", "--watchdog", "on"),
            *("--json", str(out), "--quiet"),
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "home1 cpo watchdog=on" in run.stdout
    assert json.loads(out.read_text())["episodes"] == 1
