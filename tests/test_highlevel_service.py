"""The highlevel service's message handling against the in-process core, with maps late.

In lockstep a tick's LOMap may arrive after the next tick's odometry (perception publishes the
maps last, off the command's path). The service must then give each tick the sub-goal the
in-process planner gives it: the final leg taken the tick after a map shows the goal."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from zenav import keys
from zenav.bus import MemoryBus
from zenav.eval import runner
from zenav.eval.runner import load_eval_config, make_stack, run_episode
from zenav.msg import Congestion, Goal, LoMap, Odom, Subgoal
from zenav.planning.highlevel import HighLevel, HighLevelConfig, load_highlevel_config
from zenav.planning.oracle import Oracle, load_oracle_config
from zenav.sim.world import load_sim_config, make_world
from zenav.worlds.scenario import load_scenario


def _record(monkeypatch, hcfg: HighLevelConfig) -> tuple[list[dict[str, Any]], tuple[float, float]]:  # type: ignore[no-untyped-def]
    """One in-process hierarchy episode on home2 with the planner settings ``hcfg``: each
    tick's planner inputs and decision, and the goal."""
    ticks: list[dict[str, Any]] = []
    step = HighLevel.step
    monkeypatch.setattr(runner, "load_highlevel_config", lambda *a: hcfg)

    def recorded(self, t, pose, lomap, mask, update_distance):  # type: ignore[no-untyped-def]
        d = step(self, t, pose, lomap, mask, update_distance)
        ticks.append(dict(t=t, pose=pose, lomap=lomap, mask=mask, du=update_distance, d=d))
        return d

    monkeypatch.setattr(HighLevel, "step", recorded)
    world = make_world("fast", load_scenario("home2"), load_sim_config())
    stack = make_stack("ddqn", "cpo", safety=False)
    ep = run_episode(world, stack, Oracle(load_oracle_config()), load_eval_config(), 0, 3, task=0)
    world.close()
    assert ep.success
    goal = stack.highlevel.goal
    assert goal is not None
    return ticks, goal


@pytest.mark.parametrize("lost_sight_ticks", [0, 2])
def test_late_maps_give_the_in_process_sub_goals(monkeypatch, tmp_path, lost_sight_ticks) -> None:  # type: ignore[no-untyped-def]
    """The shipped planner settings, and with the watch on the line to the sub-goal
    (``lost_sight_ticks``), which also looks at every tick's map."""
    from services.highlevel import HighLevelService, HighLevelServiceConfig

    settings = tmp_path / "highlevel.yaml"
    settings.write_text(f"base: config/highlevel.yaml\nlost_sight_ticks: {lost_sight_ticks}\n")
    ticks, goal = _record(monkeypatch, load_highlevel_config(str(settings)))
    monkeypatch.undo()
    reasons = [tk["d"].reason for tk in ticks]
    assert "final" in reasons and "sighted" not in reasons[:1]
    assert ("lost" in reasons) == bool(lost_sight_ticks)
    svc = HighLevelService(HighLevelServiceConfig(highlevel=str(settings)), MemoryBus())
    sent: dict[int, Subgoal] = {}

    def publish(topic: str, msg: Any) -> None:
        if topic == keys.SUBGOAL:
            assert msg.seq not in sent
            sent[msg.seq] = msg

    svc.publish = publish  # type: ignore[method-assign]
    svc.on_goal(Goal(x=goal[0], y=goal[1], id=0))
    late: list[LoMap] = []
    deferred = 0
    for k, tk in enumerate(ticks):
        x, y, yaw = tk["pose"]
        svc.on_odom(Odom(x=x, y=y, yaw=yaw, v=0.0, w=0.0, stamp=tk["t"], seq=k))
        svc.on_congestion(
            Congestion(congestion=0.0, update_distance=tk["du"], stamp=tk["t"], seq=k)
        )
        deferred += svc.deferred is not None
        for m in late:  # the previous tick's map, after this tick's odometry
            svc.on_lomap(m)
        late = []
        lomap = LoMap(
            grids=tk["lomap"][None],
            resolution=0.05,
            mask=tk["mask"],
            invalid_fraction=0.0,
            degraded=False,
            stamp=tk["t"],
            seq=k,
        )
        if k not in sent:  # the tick waits for its own map (a decision): lockstep sends it
            svc.on_lomap(lomap)
        else:
            late.append(lomap)
        assert k in sent, f"tick {k} unanswered"
    assert deferred > 0  # ticks did wait for the previous tick's map
    for k, tk in enumerate(ticks):
        d, m = tk["d"], sent[k]
        assert (m.x, m.y, m.sector, m.reason) == (d.x, d.y, d.sector, d.reason), k
    assert np.isclose(sent[len(ticks) - 1].x, ticks[-1]["d"].x)
