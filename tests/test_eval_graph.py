"""A seeded episode through the launched graph and in one process: same trajectory, same metrics."""

from __future__ import annotations

import dataclasses

import numpy as np

from zenav.eval.graph import GraphEvaluator
from zenav.eval.runner import Trace, load_eval_config, make_stack, run_episode
from zenav.planning.oracle import Oracle, load_oracle_config
from zenav.sim.world import load_sim_config, make_world
from zenav.worlds.scenario import load_scenario


def _both(scenario: str, highlevel: str, lowlevel: str, seed: int, **graph: str):  # type: ignore[no-untyped-def]
    """One seeded episode in one process and through the launched graph: (in-process
    episode, its positions, graph episode, its positions)."""
    cfg = load_eval_config()
    oracle = Oracle(load_oracle_config())
    world = make_world("fast", load_scenario(scenario), load_sim_config())
    trace = Trace()
    stack = make_stack(highlevel, lowlevel, safety=True)
    ref = run_episode(world, stack, oracle, cfg, 0, seed, task=0, trace=trace)
    world.close()
    with GraphEvaluator(highlevel, lowlevel, safety=True, **graph) as ge:
        ep, traj = ge.run(scenario, oracle, cfg, 0, seed, task=0)
    return ref, np.array(trace.poses)[:, :2], ep, traj


def test_graph_and_in_process_episodes_match() -> None:
    ref, mine, ep, traj = _both("restaurant", "direct", "dwa", 11)
    assert ref.success and ep.success
    assert len(traj) == len(mine)
    assert np.allclose(traj, mine, atol=1e-9)
    assert (ep.collisions, ep.time) == (ref.collisions, ref.time)
    assert abs(ep.path_length - ref.path_length) < 1e-6
    assert ep.interventions == ref.interventions


def test_consecutive_graph_episodes_match_in_process_ones() -> None:
    """Services keep no state across episodes that an in-process run would not have."""
    cfg = load_eval_config()
    oracle = Oracle(load_oracle_config())
    world = make_world("fast", load_scenario("restaurant"), load_sim_config())
    stack = make_stack("direct", "dwa", safety=True)
    refs = [run_episode(world, stack, oracle, cfg, i, 20 + i, task=i) for i in range(2)]
    world.close()
    with GraphEvaluator("direct", "dwa", safety=True) as ge:
        eps = [ge.run("restaurant", oracle, cfg, i, 20 + i, task=i)[0] for i in range(2)]
    for ref, ep in zip(refs, eps, strict=True):
        assert (ep.success, ep.collisions, ep.time, ep.interventions) == (
            ref.success,
            ref.collisions,
            ref.time,
            ref.interventions,
        )


def test_composed_graph_with_the_learned_policies_matches_in_process() -> None:
    """The shipped hierarchy (DDQN sub-goals, CPO controller) with perception and both planners
    composed in one process: ticks that choose a sub-goal wait for their map, the others do
    not, and the episode is the in-process one."""
    ref, mine, ep, traj = _both("home1", "ddqn", "cpo", 5, graph="launch/sim_composed.yaml")
    assert ref.success and ep.success and ref.subgoals >= 2
    assert len(traj) == len(mine) and np.allclose(traj, mine, atol=1e-9)
    assert (ep.collisions, ep.time, ep.subgoals) == (ref.collisions, ref.time, ref.subgoals)


def test_final_leg_by_sight_is_taken_on_the_same_tick_through_the_graph(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """The hierarchy on home2 through the launched graph, every service its own process: the
    planner sees each tick's map after answering it (the maps come off the path, from another
    process) and takes the final leg the tick after a map shows the goal, as in one process."""
    from zenav.planning.highlevel import HighLevel

    sightings: list[bool] = []
    see = HighLevel.see

    def counted(self, pose, lomap):  # type: ignore[no-untyped-def]
        sightings.append(see(self, pose, lomap))
        return sightings[-1]

    monkeypatch.setattr(HighLevel, "see", counted)
    ref, mine, ep, traj = _both("home2", "ddqn", "cpo", 3)
    assert any(sightings)  # the in-process run took its last leg by sight
    assert ref.success and ep.success
    assert len(traj) == len(mine) and np.allclose(traj, mine, atol=1e-9)
    assert (ep.collisions, ep.time, ep.subgoals) == (ref.collisions, ref.time, ref.subgoals)


def test_lidar_noise_reaches_the_world_in_process_and_through_the_graph() -> None:
    """``zenav eval --lidar-noise``: the noisy episode differs from the noise-free one, and it
    is the same episode in one process and through the graph (the sim service seeds its noise
    as the in-process world does); records of noisy runs never mix with noise-free ones."""
    from zenav.eval.runner import EvalSpec, evaluate

    base = EvalSpec("home1", "direct", "dwa", 1, seed=4, task=1)
    noisy = dataclasses.replace(base, lidar_noise=0.03)
    assert base.key() != noisy.key()
    clean = evaluate(base, progress=False)[1][0]
    inproc = evaluate(noisy, progress=False)[1][0]
    graph = evaluate(dataclasses.replace(noisy, graph=True), progress=False)[1][0]
    assert inproc.path_length != clean.path_length
    assert (graph.success, graph.collisions, graph.time) == (
        inproc.success,
        inproc.collisions,
        inproc.time,
    )
    assert abs(graph.path_length - inproc.path_length) < 1e-6


def test_crowd_switch_through_the_graph_matches_in_process(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """The CPO controller among the restaurant's diners, every service its own process: the
    lowlevel service runs the crowd switch's free-space test as soon as scan and odometry are
    in (before the obstacle encoding), and the episode is the in-process one, where the switch
    is updated inside the tick."""
    from zenav.policy.lowlevel import CrowdSwitch

    on: list[bool] = []
    update = CrowdSwitch.update

    def counted(self, ranges, pose, stamp):  # type: ignore[no-untyped-def]
        on.append(update(self, ranges, pose, stamp))
        return on[-1]

    monkeypatch.setattr(CrowdSwitch, "update", counted)
    ref, mine, ep, traj = _both("restaurant", "direct", "cpo", 11)
    assert any(on) and not all(on)  # the crowd model took charge, and handed it back
    assert len(traj) == len(mine) and np.allclose(traj, mine, atol=1e-9)
    assert (ep.success, ep.collisions, ep.time) == (ref.success, ref.collisions, ref.time)
