"""The learned low-level policy: observation parity, the training env, CPO's solver, the
trainers on a tiny budget, model files, and the shipped models driving."""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env
from scans import circle_ranges
from scipy.optimize import minimize

from zenav.config import ROOT, project_path
from zenav.errors import ConfigError, ModelError
from zenav.perception.core import (
    Perception,
    load_perception_config,
    min_pool,
    obstacle_list,
    padded_obstacles,
)
from zenav.policy.features import (
    FeatureSpec,
    MoverHistory,
    MoverTest,
    in_runs,
    moved_in,
    obstacles_batch,
    pool_batch,
    to_command,
)
from zenav.policy.lowlevel import (
    CrowdConfig,
    CrowdSwitch,
    LearnedPolicy,
    LowLevelObs,
    load_lowlevel_config,
    make_motion_policy,
    reads_scan,
    subgoal_in_robot_frame,
)
from zenav.policy.modelfile import read_actor_mean, read_model
from zenav.policy.modelfile import write_model as write_model_file
from zenav.policy.nets import Actor, load_actor, save_model
from zenav.sim.robot import load_robot
from zenav.sim.world import make_world
from zenav.train import cpo
from zenav.train.lowlevel import Trainer, load_train_config, train, validate_with_env
from zenav.train.lowlevel_env import SubgoalEnv, SubgoalVecEnv, load_env_config
from zenav.worlds.scenario import scenario_from_dict

PCFG = load_perception_config()


def small_env_cfg(n: int = 4):
    return dataclasses.replace(load_env_config(), num_envs=n, maps=8, max_steps=60)


# -- observation parity ------------------------------------------------------------------------


def test_batched_features_equal_the_deployed_perception_path():
    rng = np.random.default_rng(0)
    scans = rng.uniform(0.3, 8.0, (6, PCFG.beams)).astype(np.float32)
    scans[scans > 6.0] = np.inf
    scans[0, :40] = np.nan  # an unknown block
    scans[1, :] = np.inf  # nothing in range
    scans[2, ::30] = 1.5  # ties: equal distances, sorted by bearing
    pooled, bearings = pool_batch(scans, PCFG)
    obst = obstacles_batch(pooled, bearings, PCFG.safe_distance)
    for i in range(len(scans)):
        p1, b1 = min_pool(scans[i], PCFG)
        np.testing.assert_array_equal(pooled[i], p1)
        np.testing.assert_array_equal(bearings[i], b1)
        ref = padded_obstacles(obstacle_list(p1, b1, PCFG), PCFG)
        np.testing.assert_allclose(obst[i], ref, atol=1e-6)


def test_env_observation_equals_what_the_controller_builds():
    """The env's newest frame for a world state equals the deployed policy's features for the
    same scan, odometry and sub-goal (the perception service's outputs)."""
    env = SubgoalVecEnv(small_env_cfg(2), seed=3)
    env.reset(seed=3)
    for _ in range(5):
        obs, *_ = env.step(np.array([[0.5, 0.2], [0.0, -0.3]], np.float32))
    spec = env.feature_spec
    scans = env.world.scans()
    perc = Perception(PCFG)
    fake = LearnedPolicy.__new__(LearnedPolicy)
    fake.pcfg, fake.spec, fake.frame_spec, fake.movers = PCFG, spec, spec, None
    rb = env.robot
    for e in range(2):
        out = perc.process_lidar(scans[e], rb)
        x, y, yaw = env.world.pose[e]
        sub = subgoal_in_robot_frame((x, y, yaw), *env.subgoal[e])
        v, w = env.world.twist[e]
        frame = fake.features(LowLevelObs(out.ranges, out.pooled, out.points, v, w, sub))
        np.testing.assert_allclose(obs[e, : spec.frame_dim], frame[0], atol=1e-5)


def test_env_mover_flags_equal_what_the_controller_builds():
    """With mover flags, every tick's frame of the env (pedestrians walking, the robot
    driving) equals the deployed policy's for the same scans and poses; the flags fire."""
    cfg = dataclasses.replace(small_env_cfg(2), movers=True, pedestrians=(12, 12))
    env = SubgoalVecEnv(cfg, seed=5, autoreset=False)
    env.set_max_pedestrians(12)
    obs, _ = env.reset(seed=5)
    spec = env.feature_spec
    assert spec.movers and spec.frame_dim == spec.sectors * 4 + 5
    perc = Perception(PCFG)
    fakes = []
    for _ in range(2):
        fake = LearnedPolicy.__new__(LearnedPolicy)
        fake.pcfg, fake.spec, fake.frame_spec = PCFG, spec, spec
        fake.movers = MoverHistory(1, PCFG, cfg.mover_test)
        fakes.append(fake)
    fired = 0
    for tick in range(12):
        if tick:
            obs, *_ = env.step(np.array([[0.3, 0.2], [0.1, -0.3]], np.float32))
        scans = env.world.scans()
        for e, fake in enumerate(fakes):
            out = perc.process_lidar(scans[e], env.robot)
            x, y, yaw = env.world.pose[e]
            sub = subgoal_in_robot_frame((x, y, yaw), *env.subgoal[e])
            v, w = env.world.twist[e]
            o = LowLevelObs(out.ranges, out.pooled, out.points, v, w, sub, (x, y, yaw), 0.1 * tick)
            frame = fake.features(o)
            np.testing.assert_allclose(obs[e, : spec.frame_dim], frame[0], atol=1e-5)
            fired += int(frame[0, spec.sectors * 3 + 5 :].sum())
    assert fired > 0, "twelve pedestrians walked and no sector was flagged"


def test_in_runs_marks_exactly_the_long_runs():
    rng = np.random.default_rng(0)
    for hit, run in [(rng.uniform(size=(6, 40)) < 0.6, r) for r in (1, 3, 4)] + [
        (np.ones((2, 3), bool), 4),  # rows shorter than a run hold none
        (np.ones((2, 4), bool), 4),
    ]:
        got = in_runs(hit, run)
        for row, want in zip(hit, got, strict=True):
            brute = np.zeros_like(row)
            i = 0
            while i < len(row):
                j = i
                while j < len(row) and row[j]:
                    j += 1
                if j - i >= run:
                    brute[i:j] = True
                i = max(j, i + 1)
            np.testing.assert_array_equal(want, brute)


def test_compiled_free_space_test_is_the_numpy_one_beam_for_beam():
    # the trainers run the compiled pass, the deployed controller the numpy one: they must
    # flag the same beams
    from zenav.policy.mover_kernels import moved_in_row
    from zenav.sim.world import make_world
    from zenav.worlds.scenario import load_scenario

    pcfg = load_perception_config()
    ang = pcfg.angles().astype(np.float64)
    rng = np.random.default_rng(3)
    for run in (1, 4):
        test = MoverTest(run=run)
        args = (ang, pcfg.angle_min, pcfg.increment, test)
        world = make_world("fast", load_scenario("restaurant"))
        world.reset(5)
        seen: list[tuple[np.ndarray, np.ndarray]] = []
        movers = 0
        for _ in range(60):
            world.step(float(rng.uniform(0.0, 0.5)), float(rng.uniform(-1.0, 1.0)))
            scan = np.asarray(world.scan(), np.float64)
            scan[rng.uniform(size=scan.size) < 0.02] = np.nan  # dropped beams
            seen.append((scan, np.array(world.pose, np.float64)))
            if len(seen) > test.lag:
                old, old_pose = seen[-1 - test.lag]
                old = np.where(np.isfinite(old), old, pcfg.range_max)
                now = (scan[None], seen[-1][1][None], old[None], old_pose[None])
                want = moved_in(*now, *args)
                got = np.empty(scan.size, bool)
                moved_in_row(
                    scan, now[1][0], old, old_pose, ang, pcfg.angle_min, pcfg.increment,
                    test.distance, test.margin, test.run, got,
                )  # fmt: skip
                np.testing.assert_array_equal(got, want[0])
                movers += int(want.any())
        assert movers > 0, "the diners walked and the test saw none move in"


@pytest.mark.parametrize("compiled", [True, False], ids=["compiled", "numpy"])
def test_mover_history_flags_what_the_numpy_test_flags_against_the_scan_lag_ticks_before(
    compiled: bool,
) -> None:
    # MoverHistory (compiled for the trainers, numpy for the deployed controller: ring of
    # scans, free-space test, sector pooling) against the same bookkeeping written out here
    # over moved_in, for envs updated out of step
    pcfg = load_perception_config()
    test = MoverTest()
    ang = pcfg.angles().astype(np.float64)
    rng = np.random.default_rng(11)
    n = 3
    hist = MoverHistory(n, pcfg, test, compiled=compiled)
    ring: list[list[tuple[np.ndarray, np.ndarray]]] = [[] for _ in range(n)]
    flagged = 0
    for tick in range(40):
        idx = np.flatnonzero(rng.uniform(size=n) < 0.7)
        if tick == 20:
            hist.restart(np.array([1]))
            ring[1] = []
        # a wall 2 m ahead, and a 0.4 m person walking in across it (beams 500-560)
        scans = np.full((len(idx), pcfg.beams), 2.0)
        scans[:, rng.integers(0, pcfg.beams, 20)] = np.nan
        poses = np.zeros((len(idx), 3))
        poses[:, 0] = 0.01 * tick
        for k, e in enumerate(idx):
            c = 480 + (tick * 7 + 13 * e) % 120
            scans[k, c : c + 30] = 1.0
        got = hist.update(idx, scans, poses)
        for k, e in enumerate(idx):
            ring[e].append((scans[k], poses[k]))
            want = np.zeros(pcfg.beams // pcfg.pool, bool)
            if len(ring[e]) > test.lag:
                old, old_pose = ring[e][-1 - test.lag]
                old = np.where(np.isfinite(old), old, pcfg.range_max)
                beams = moved_in(
                    scans[k][None], poses[k][None], old[None], old_pose[None], ang,
                    pcfg.angle_min, pcfg.increment, test,
                )[0]  # fmt: skip
                want = beams.reshape(-1, pcfg.pool).any(1)
            np.testing.assert_array_equal(got[k], want)
            flagged += int(want.any())
    assert flagged > 10


# -- env --------------------------------------------------------------------------------------


def test_gymnasium_env_checker_passes():
    env = SubgoalEnv(small_env_cfg(1))
    check_env(env, skip_render_check=True)


def test_seeded_env_is_deterministic():
    def run(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        env = SubgoalVecEnv(small_env_cfg(3), seed=seed)
        env.set_max_pedestrians(6)
        o, _ = env.reset(seed=seed)
        rng = np.random.default_rng(1)
        rs, cs = [], []
        for _ in range(80):
            o, r, _, _, info = env.step(rng.uniform(-1, 1, (3, 2)).astype(np.float32))
            rs.append(r)
            cs.append(info["cost"])
        return o, np.array(rs), np.array(cs)

    a, b, c = run(5), run(5), run(6)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a[0], c[0])


def test_reward_progress_arrival_and_collisions_do_not_end_episodes():
    cfg = dataclasses.replace(small_env_cfg(1), pedestrians=(0, 0), max_steps=400)
    env = SubgoalVecEnv(cfg, seed=0, autoreset=False)
    for seed in range(50):  # a draw whose sub-goal has 2.2 m of open floor to its -x side
        env.reset(seed=seed)
        geo = env.pool.get(int(env.map_index[0]))[1]
        line = env.subgoal[0] + np.linspace(-2.2, 0, 12)[:, None] * np.array([[1.0, 0.0]])
        lo = np.array(env.pool.get(int(env.map_index[0]))[0].bounds)[:2]
        if geo.clearance(line).min() >= 0.35 and (line >= lo + 0.35).all():
            break
    else:
        raise AssertionError("no open line in 50 draws")
    # place the robot 2 m from its sub-goal, facing it, in the open
    env.world.pose[0] = [env.subgoal[0, 0] - 2.0, env.subgoal[0, 1], 0.0]
    env.prev_dist = env._polar()[0]
    full = np.array([[1.0, 0.0]], np.float32)  # v_max straight ahead
    _, r, term, _, info = env.step(full)
    assert r[0] > cfg.step_reward  # progress outweighs the step penalty
    for _ in range(60):
        _, r, term, _, info = env.step(full)
        if term[0]:
            break
    assert term[0] and r[0] > cfg.arrival_reward * 0.9
    # now drive into the nearest wall: contact costs 1 per tick and ends nothing
    env._next_subgoal(0)
    costs, terms = [], []
    for _ in range(300):
        _, _, term, trunc, info = env.step(full)
        costs.append(info["cost"][0])
        terms.append(term[0] or trunc[0])
        if sum(costs) >= 3:
            break
    assert sum(costs) >= 3, "never touched anything"
    first = costs.index(1.0)
    assert not any(terms[first:])


def test_unyielding_share_of_fresh_starts_have_pedestrians_blind_to_the_robot():
    """``unyielding_p``: that share of fresh starts (drawn per start) runs pedestrians that do
    not see the robot; 0 keeps every one seeing it; out of [0, 1] is refused."""
    for p, lo, hi in ((0.0, 0, 0), (1.0, 64, 64), (0.5, 16, 48)):
        cfg = dataclasses.replace(small_env_cfg(4), unyielding_p=p)
        env = SubgoalVecEnv(cfg, seed=0, autoreset=False)
        env.reset(seed=0)
        blind = 0
        for _ in range(16):
            for e in range(4):
                env._start_fresh(e)
            blind += int((~env.world.ped_sees_robot).sum())
        assert lo <= blind <= hi, (p, blind)
    with pytest.raises(ValueError, match="unyielding_p"):
        dataclasses.replace(small_env_cfg(1), unyielding_p=1.5).validate()


def test_tight_share_of_subgoals_in_sight_graze_an_obstacle_mid_way():
    """``tight_p``: that share of the sub-goals in sight lies along a line on which the robot's
    surface comes within ``tight_band`` of an obstacle away from the line's ends (measured
    here on a line ten times finer than the sampler's); every line stays in sight; 0 leaves
    the share where the maps put it; out of range is refused."""

    def grazing(p: float) -> float:
        cfg = dataclasses.replace(small_env_cfg(4), indoor_p=1.0, tight_p=p)
        env = SubgoalVecEnv(cfg, seed=0, autoreset=False)
        env.reset(seed=0)
        r, band = env.robot.radius, cfg.tight_band
        hits = []
        for k in range(60):
            e = k % 4
            env._start_fresh(e)
            _, geo, indoor = env.pool.get(int(env.map_index[e]))
            assert indoor
            a, b = env.world.pose[e, :2], env.subgoal[e]
            length = float(np.hypot(*(b - a)))
            s = np.linspace(0.0, length, 200)
            clear = geo.clearance(a[None] + (s / max(length, 1e-9))[:, None] * (b - a)[None])
            assert clear.min() >= r - 0.05, "a sub-goal out of sight"
            inner = (s >= 2 * r) & (s <= length - 2 * r)
            hits.append(bool(inner.any() and clear[inner].min() <= r + band))
        return float(np.mean(hits))

    plain, tight = grazing(0.0), grazing(1.0)
    assert tight >= 0.8 and tight >= plain + 0.3, (plain, tight)
    with pytest.raises(ValueError, match="tight_p"):
        dataclasses.replace(small_env_cfg(1), tight_p=1.5).validate()


# -- CPO solver -------------------------------------------------------------------------------


def test_pedestrian_berth_costs_like_a_near_miss():
    """``ped_near_distance``: a pedestrian within it of the robot's surface costs near_cost
    (from the sim's truth); beyond it, or with the berth off, nothing."""
    for berth, gap, expected in ((0.3, 0.2, True), (0.3, 0.5, False), (0.0, 0.2, False)):
        cfg = dataclasses.replace(small_env_cfg(1), ped_near_distance=berth)
        env = SubgoalVecEnv(cfg, seed=0, autoreset=False)
        env.reset(seed=0)
        w = env.world
        w.npeds[0] = 1
        w.ped_pos[0, 0] = w.pose[0, :2] + [env.robot.radius + w.ped_r[0] + gap, 0.0]
        env._nearest[:] = np.inf  # no static obstacle in the near zone
        w.in_collision[:] = False
        assert env._cost()[0] == (cfg.near_cost if expected else 0.0), (berth, gap)


def test_berth_for_movers_only_costs_where_a_flag_covers_the_pedestrian():
    """``berth_movers_only``: the berth costs only for a pedestrian in a sector whose mover
    flag is set (the sector it stands in, or one its body covers); a flag elsewhere, or none,
    leaves it to the walls' near zone; without mover flags the option is refused."""
    cfg = dataclasses.replace(
        small_env_cfg(1), ped_near_distance=0.3, movers=True, berth_movers_only=True
    )
    env = SubgoalVecEnv(cfg, seed=0, autoreset=False)
    env.reset(seed=0)
    w = env.world
    w.npeds[0] = 1
    gap = 0.2
    bearing = 1.0  # [rad] from the robot's heading
    reach = env.robot.radius + w.ped_r[0] + gap
    w.ped_pos[0, 0] = w.pose[0, :2] + reach * np.array(
        [math.cos(w.pose[0, 2] + bearing), math.sin(w.pose[0, 2] + bearing)]
    )
    env._nearest[:] = np.inf
    w.in_collision[:] = False
    width = PCFG.increment * PCFG.pool
    own = int((bearing - PCFG.angle_min) // width)  # the sector the pedestrian's centre is in
    k = env._flags.shape[1]
    for flagged, expected in (
        ((), False),
        ((own,), True),
        (((own + 1) % k,), True),  # its body reaches the next sector at this range
        (((own + k // 2) % k,), False),  # behind the robot
    ):
        env._flags[:] = False
        env._flags[0, list(flagged)] = True
        assert env._cost()[0] == (cfg.near_cost if expected else 0.0), flagged
    with pytest.raises(ValueError, match="berth_movers_only"):
        dataclasses.replace(cfg, movers=False).validate()


def test_contact_onset_costs_once_per_contact():
    """``onset_cost`` is paid on the first tick of a contact only; every tick in contact pays
    ``contact_cost``; a new contact after a clear tick pays the onset again."""
    cfg = dataclasses.replace(small_env_cfg(1), contact_cost=0.2, onset_cost=1.0)
    env = SubgoalVecEnv(cfg, seed=0, autoreset=False)
    env.reset(seed=0)
    got = []
    for touching in (True, True, True, False, True):
        env.world.in_collision[:] = touching
        env._nearest[:] = env.robot.radius if touching else np.inf
        got.append(float(env._cost()[0]))
    assert got == [1.2, 0.2, 0.2, 0.0, 1.2]


def test_pedestrian_cost_scale_weighs_people_above_walls():
    """``ped_cost_scale`` multiplies a tick's cost when a pedestrian is within near_distance;
    the same contact with a wall costs the plain amount."""
    cfg = dataclasses.replace(small_env_cfg(1), ped_cost_scale=3.0)
    env = SubgoalVecEnv(cfg, seed=0, autoreset=False)
    env.reset(seed=0)
    w = env.world
    w.in_collision[:] = True
    env._nearest[:] = env.robot.radius
    w.npeds[0] = 1
    for gap, expected in ((0.0, 3.0), (cfg.near_distance + 0.5, 1.0)):
        w.ped_pos[0, 0] = w.pose[0, :2] + [env.robot.radius + w.ped_r[0] + gap, 0.0]
        env._was_contact[:] = True
        assert env._cost()[0] == expected * cfg.contact_cost, gap


def test_conjugate_gradient_solves_spd_systems():
    rng = np.random.default_rng(0)
    M = rng.normal(size=(8, 8))
    H = torch.tensor(M @ M.T + np.eye(8))
    b = torch.tensor(rng.normal(size=8))
    x = cpo.conjugate_gradient(lambda v: H @ v, b, 20)
    np.testing.assert_allclose((H @ x).numpy(), b.numpy(), atol=1e-4)


@pytest.mark.parametrize("trial", range(40))
def test_cpo_step_matches_scipy_on_the_same_problem(trial: int):
    rng = np.random.default_rng(trial)
    n = 5
    M = rng.normal(size=(n, n))
    H = M @ M.T + 0.5 * np.eye(n)
    g, b = rng.normal(size=n), rng.normal(size=n)
    c, delta = float(rng.normal() * 0.5), 0.05
    Hi = np.linalg.inv(H)
    v, w = Hi @ g, Hi @ b
    dual = cpo.solve_dual(float(g @ v), float(b @ v), float(b @ w), c, delta)
    x = cpo.step_direction(torch.tensor(v), torch.tensor(w), dual).numpy()
    trust = {"type": "ineq", "fun": lambda x: delta - 0.5 * x @ H @ x}
    if dual.case == 0:  # infeasible: the steepest cost decrease within the trust region
        ref = minimize(lambda x: b @ x, np.zeros(n), constraints=[trust], method="SLSQP")
        assert c + b @ ref.x > 0, "scipy finds a feasible point where CPO says none exists"
    else:
        cons = [{"type": "ineq", "fun": lambda x: -(c + b @ x)}, trust]
        ref = minimize(
            lambda x: -g @ x,
            np.zeros(n),
            constraints=cons,
            method="SLSQP",
            options={"ftol": 1e-12, "maxiter": 500},
        )
        assert c + b @ x <= 1e-6 and 0.5 * x @ H @ x <= delta * (1 + 1e-6)
    assert ref.success
    np.testing.assert_allclose(x, ref.x, atol=2e-3)


@pytest.mark.parametrize("trial", range(40))
def test_cpo_plane_step_is_the_dual_step_when_estimates_share_a_batch(trial: int):
    """With a = (q, r), e = (r, s) and the Gram matrix [[q, r], [r, s]] of one batch, the
    problem restricted to the plane of v and w is the full one: same step, same case."""
    rng = np.random.default_rng(1000 + trial)
    n = 6
    M = rng.normal(size=(n, n))
    H = M @ M.T + 0.5 * np.eye(n)
    g, b = rng.normal(size=n), rng.normal(size=n)
    c, delta = float(rng.normal() * 0.5), 0.05
    v, w = np.linalg.solve(H, g), np.linalg.solve(H, b)
    q, r, s = float(g @ v), float(b @ v), float(b @ w)
    dual = cpo.solve_dual(q, r, s, c, delta)
    x = cpo.step_direction(torch.tensor(v), torch.tensor(w), dual).numpy()
    alpha, beta, case = cpo.subspace_step((q, r), (r, s), ((q, r), (r, s)), c, delta)
    assert case == dual.case
    np.testing.assert_allclose(alpha * v + beta * w, x, atol=1e-6)


@pytest.mark.parametrize("trial", range(30))
def test_cpo_plane_step_is_the_best_point_of_a_grid(trial: int):
    """a and e need not be M's rows (cross-fitted estimates are not): the plane problem
    max a.z s.t. c + e.z <= 0, z.M.z / 2 <= delta, against a dense grid over the trust
    region's bounding box (SLSQP stalls on some of these from an infeasible start)."""
    rng = np.random.default_rng(2000 + trial)
    A = rng.normal(size=(2, 2))
    M = A @ A.T + 0.1 * np.eye(2)
    a, e = rng.normal(size=2), rng.normal(size=2)
    c, delta = float(rng.normal() * 0.3), 0.05
    alpha, beta, case = cpo.subspace_step(
        (a[0], a[1]), (e[0], e[1]), ((M[0, 0], M[0, 1]), (M[1, 0], M[1, 1])), c, delta
    )
    z = np.array([alpha, beta])
    half = np.sqrt(2 * delta * np.diag(np.linalg.inv(M)))
    g0, g1 = np.meshgrid(*(np.linspace(-h, h, 801) for h in half), indexing="ij")
    grid = np.stack([g0.ravel(), g1.ravel()], 1)
    grid = grid[0.5 * np.einsum("ni,ij,nj->n", grid, M, grid) <= delta]
    assert 0.5 * z @ M @ z <= delta * (1 + 1e-6)
    cell = 2 * half.max() / 800  # the grid's resolution bounds how far its best point can be
    tol = 2 * cell * max(np.linalg.norm(a), np.linalg.norm(e))
    if case == 0:  # infeasible: the lowest cost within the trust region, still above zero
        assert c + (grid @ e).min() > 0
        assert e @ z <= (grid @ e).min() + tol
    else:
        assert c + e @ z <= 1e-6
        feasible = grid[c + grid @ e <= 0]
        assert abs(a @ z - (feasible @ a).max()) <= tol


def test_cross_estimates_are_free_of_each_samples_own_product():
    """Per-sample vectors whose population means are orthogonal (zero) but which are
    strongly anti-correlated sample by sample, in many more dimensions than samples, as a
    network's reward and cost gradients are: the same-batch product of the means is far from
    zero (about -dim / N), the cross-fitted one is not (its spread is about sqrt(dim) * 2 / N)."""
    rng = np.random.default_rng(0)
    N, dim = 200, 2000
    u = torch.tensor(rng.normal(size=(N, dim)))
    xs, ys = u, -u + 0.3 * torch.tensor(rng.normal(size=(N, dim)))
    same = float(xs.mean(0) @ ys.mean(0))
    half = torch.arange(N) % 2 == 0
    cross = cpo.cross_estimates(
        (xs[half].mean(0), xs[~half].mean(0)), (ys[half].mean(0), ys[~half].mean(0))
    )
    assert same < -0.8 * dim / N
    assert abs(cross) < 4 * dim**0.5 * 2 / N


def test_cpo_dual_covers_every_case():
    assert cpo.solve_dual(1.0, 0.1, 1.0, -10.0, 0.01).case == 3  # far from the constraint
    assert cpo.solve_dual(1.0, 0.1, 1.0, -0.05, 0.01).case == 2
    assert cpo.solve_dual(1.0, 0.1, 1.0, 0.05, 0.01).case == 1
    assert cpo.solve_dual(1.0, 0.1, 1.0, 10.0, 0.01).case == 0  # infeasible: recover
    assert cpo.solve_dual(1.0, 0.0, 0.0, -1.0, 0.01).case == 4  # no cost gradient


# -- trainers ---------------------------------------------------------------------------------


def tiny_cfg(algo: str, tmp: Path, **cpo_fields):
    """The shipped recipe of ``algo`` cut to a tiny budget; ``cpo_fields`` override its cpo block."""
    cfg = load_train_config(f"config/train/lowlevel_{algo}.yaml")
    return dataclasses.replace(
        cfg,
        cpo=dataclasses.replace(cfg.cpo, **cpo_fields),
        total_steps=4 * 32 * 3,
        rollout_steps=32,
        eval_every=3,
        eval_episodes=4,
        checkpoint_every=1,
        critic_epochs=2,
        threads=1,
        select_episodes=0,  # the shipped recipe selects its export on 1536 fresh sub-goals
        run_dir=str(tmp / "run"),
        model=str(tmp / "model.safetensors"),
    )


@pytest.mark.parametrize("cross_fit", [False, True])
def test_cpo_update_respects_trust_region_and_constraint(tmp_path: Path, cross_fit: bool):
    tr = Trainer(tiny_cfg("cpo", tmp_path, cross_fit=cross_fit), small_env_cfg())
    batch, stats = tr.collect()
    assert batch.cost_rate == pytest.approx(stats["cost_rate"])
    before = [p.detach().clone() for p in tr.actor.parameters()]

    def surrogates() -> tuple[float, float]:
        with torch.no_grad():
            lp = tr.actor.dist(batch.obs).log_prob(batch.act).sum(-1)
            ratio = torch.exp(lp - batch.logp)
            adv = (batch.adv - batch.adv.mean()) / (batch.adv.std() + 1e-8)
            return float((ratio * adv).mean()), float(
                (ratio * (batch.cadv - batch.cadv.mean())).mean()
            )

    s0, c0 = surrogates()
    info = tr.update_cpo(batch)
    s1, c1 = surrogates()
    assert info["c"] == pytest.approx(batch.cost_rate - tr.cfg.cpo.cost_limit)
    moved = any(not torch.equal(a, b) for a, b in zip(before, tr.actor.parameters(), strict=True))
    if info["backtracks"] >= 0:
        assert moved and info["kl"] <= tr.cfg.cpo.delta + 1e-9
        if not cross_fit:  # cross-fitted, the line search checks the trust region only
            assert c1 - c0 <= max(-info["c"], 0.0) + 1e-6
            if info["case"] > 0:
                assert s1 >= s0
    else:
        assert not moved  # rejected: the old parameters stay


def test_ppo_update_improves_its_objective(tmp_path: Path):
    tr = Trainer(tiny_cfg("ppo", tmp_path), small_env_cfg())
    batch, _ = tr.collect()
    adv = (batch.adv - batch.adv.mean()) / (batch.adv.std() + 1e-8)

    def surrogate() -> float:
        with torch.no_grad():
            lp = tr.actor.dist(batch.obs).log_prob(batch.act).sum(-1)
            return float((torch.exp(lp - batch.logp) * adv).mean())

    s0 = surrogate()
    info = tr.update_ppo(batch)
    assert surrogate() > s0 and info["kl"] > 0
    losses = [tr.update_critics(batch)["critic_loss"] for _ in range(3)]
    assert losses[-1] < losses[0]  # the critics fit the returns


@pytest.mark.parametrize("algo", ["cpo", "ppo"])
def test_tiny_training_run_exports_logs_and_resumes(algo: str, tmp_path: Path):
    cfg = tiny_cfg(algo, tmp_path)
    env_cfg = small_env_cfg()
    path = train(cfg, env_cfg, progress=False)
    meta = json.loads(path.with_suffix(".json").read_text())
    assert meta["algo"] == algo and meta["steps"] == cfg.total_steps
    for k in ("config_hash", "wall_time_s", "seed", "eval", "date", "spec"):
        assert k in meta
    assert 0 <= meta["eval"]["eval_success"] <= 1
    with (tmp_path / "run" / "log.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [int(r["steps"]) for r in rows] == [128, 256, 384]
    assert (tmp_path / "model_curve.png").stat().st_size > 0
    assert list((tmp_path / "run" / "tb").glob("events.out.tfevents.*"))  # TensorBoard too
    if algo == "cpo":
        assert all(r["case"] != "" for r in rows)
    # resume to a larger budget: continues from the checkpoint, appends to the log
    longer = dataclasses.replace(cfg, total_steps=cfg.total_steps + 128)
    meta2 = json.loads(
        train(longer, env_cfg, resume=True, progress=False).with_suffix(".json").read_text()
    )
    assert meta2["steps"] == cfg.total_steps + 128
    with (tmp_path / "run" / "log.csv").open() as f:
        assert [int(r["steps"]) for r in csv.DictReader(f)][-2:] == [384, 512]
    # a different learning setup must not resume this run
    with pytest.raises(ConfigError, match="another config"):
        train(dataclasses.replace(longer, seed=9), env_cfg, resume=True, progress=False)


def test_several_configs_train_side_by_side_each_to_its_own_run(tmp_path: Path):
    """``zenav train lowlevel --config A B``: one process per recipe, each exporting its model
    with its metadata and logging to its run folder; one summary line per run."""

    env_file = tmp_path / "env.yaml"
    env_file.write_text(
        f"base: {project_path('config/train/lowlevel_env.yaml')}\nnum_envs: 4\nmaps: 8\n"
        "max_steps: 60\n"
    )
    files = []
    for name, seed in (("a", 0), ("b", 1)):
        f = tmp_path / f"{name}.yaml"
        f.write_text(
            f"base: {project_path('config/train/lowlevel_cpo.yaml')}\nenv: {env_file}\n"
            f"seed: {seed}\ntotal_steps: 256\nrollout_steps: 32\neval_every: 2\n"
            "eval_episodes: 4\ncheckpoint_every: 1\ncritic_epochs: 1\nselect_episodes: 0\n"
            f"tensorboard: false\nrun_dir: {tmp_path / name}\nmodel: {tmp_path / name}.safetensors\n"
        )
        files.append(str(f))
    cmd = [sys.executable, "-m", "zenav.cli", "train", "lowlevel", "--algo", "cpo", "--quiet"]
    out = subprocess.run(
        [*cmd, "--config", *files], cwd=ROOT, capture_output=True, text=True, timeout=600
    )
    assert out.returncode == 0, out.stderr
    lines = out.stdout.strip().splitlines()
    assert len(lines) == 2 and all("256 steps" in line for line in lines), out.stdout
    for line, (name, seed) in zip(lines, (("a", 0), ("b", 1)), strict=True):
        meta = json.loads((tmp_path / f"{name}.json").read_text())
        assert meta["seed"] == seed and meta["steps"] == 256
        assert (tmp_path / name / "train.out").read_text().strip().endswith(line)
    bad = subprocess.run(
        [*cmd, "--config", *files, "--out", str(tmp_path / "x.safetensors")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert bad.returncode == 2 and "one run" in bad.stderr


def test_fine_tuning_starts_from_the_init_model_and_records_it(tmp_path: Path):
    """``init``: the actor starts as the given model's, and the export says what it built on."""
    env_cfg = small_env_cfg()
    first = train(tiny_cfg("cpo", tmp_path / "a"), env_cfg, progress=False)
    cfg = dataclasses.replace(tiny_cfg("cpo", tmp_path / "b"), init=str(first))
    tr = Trainer(cfg, env_cfg)
    state, first_meta = read_model(first)
    for k, v in tr.actor.state_dict().items():
        assert np.array_equal(v.numpy(), state[k]), k
    meta = json.loads(train(cfg, env_cfg, progress=False).with_suffix(".json").read_text())
    assert meta["init"]["model"] == str(first)
    assert meta["init"]["config_hash"] == first_meta["config_hash"]
    assert meta["steps_from_scratch"] == meta["steps"] + first_meta["steps"]


def test_evaluation_counts_each_envs_first_episodes_not_the_first_to_finish(tmp_path: Path):
    """Half the envs stand still (they never arrive, so their episodes end late, at max_steps):
    they must weigh half in the evaluation, as they would in a fixed set of episodes, instead
    of being crowded out by the quick successes of the others."""
    env_cfg = small_env_cfg(4)
    tr = Trainer(tiny_cfg("cpo", tmp_path), env_cfg)
    mover = load_actor(
        project_path("models/lowlevel_cpo.safetensors"), tr.spec, [256, 256], algo="cpo"
    )

    def half_still(obs: torch.Tensor) -> torch.Tensor:
        a = mover(obs)
        a[2:, 0], a[2:, 1] = -1.0, 0.0  # v = v_min = 0, no turning
        return a

    ev = tr.evaluate(16, 7, half_still)  # type: ignore[arg-type]
    assert ev["eval_success"] <= 0.5
    assert ev["eval_ticks"] >= 0.5 * env_cfg.max_steps


def test_selection_exports_the_best_kept_actor_on_fresh_episodes(tmp_path: Path):
    cfg = dataclasses.replace(
        tiny_cfg("cpo", tmp_path), eval_every=1, select_episodes=8, select_top=2
    )
    path = train(cfg, small_env_cfg(), progress=False)
    snaps = sorted((tmp_path / "run" / "snapshots").glob("*.pt"))
    assert [int(p.stem) for p in snaps] == [128, 256, 384]  # every evaluated actor is kept
    meta = json.loads(path.with_suffix(".json").read_text())
    cands = meta["eval"]["candidates"]
    assert len(cands) == 2 and meta["eval"]["episodes"] == 8
    best = max(cands, key=lambda c: (c["eval_success"] - c["eval_collision_eps"], c["steps"]))
    assert meta["eval"]["steps"] == best["steps"]
    state, _ = read_model(path)
    kept = torch.load(
        tmp_path / "run" / "snapshots" / f"{best['steps']:09d}.pt", weights_only=True
    )["state"]
    assert all(np.array_equal(state[k], v.numpy()) for k, v in kept.items())


# -- model files ------------------------------------------------------------------------------


def spec_for(history: int = 4) -> FeatureSpec:
    rb = load_robot("sim")
    return FeatureSpec.make(PCFG, 0.0, rb.v_max, rb.w_max, history)


def write_model(path: Path, spec: FeatureSpec, hidden: list[int]) -> None:
    actor = Actor(spec.obs_dim, hidden, 0.0)
    save_model(
        path, actor, {"algo": "cpo", "spec": dataclasses.asdict(spec), "net": {"hidden": hidden}}
    )


def test_model_that_does_not_match_the_config_is_refused(tmp_path: Path):
    p = tmp_path / "m.safetensors"
    write_model(p, spec_for(history=3), [256, 256])
    with pytest.raises(ModelError, match="history: model 3, config 4"):
        load_actor(p, spec_for(), [256, 256])
    write_model(p, spec_for(), [64, 64])
    with pytest.raises(ModelError, match="hidden"):
        load_actor(p, spec_for(), [256, 256])
    with pytest.raises(ModelError, match="trained with 'cpo'"):
        write_model(p, spec_for(), [256, 256])
        load_actor(p, spec_for(), [256, 256], algo="ppo")
    p.write_bytes(b"not a model")
    with pytest.raises(ModelError, match="not a readable model"):
        load_actor(p, spec_for(), [256, 256])
    with pytest.raises(ModelError, match="no such model"):
        load_actor(tmp_path / "missing.safetensors", spec_for(), [256, 256])


def test_model_with_nan_weights_is_refused(tmp_path: Path):
    p = tmp_path / "m.safetensors"
    spec = spec_for()
    actor = Actor(spec.obs_dim, [256, 256], 0.0)
    with torch.no_grad():
        actor.net[0].weight[0, 0] = float("nan")
    save_model(
        p, actor, {"algo": "cpo", "spec": dataclasses.asdict(spec), "net": {"hidden": [256, 256]}}
    )
    with pytest.raises(ModelError, match="NaN"):
        load_actor(p, spec, [256, 256])
    with pytest.raises(ModelError, match=r"net\.0\.weight holds NaN"):
        read_actor_mean(p, spec, [256, 256])  # the deployed (numpy) loader too


def test_deployed_loader_refuses_weights_of_the_wrong_shape(tmp_path: Path):
    """Metadata that matches the config but weights that do not: the deployed loader names
    the parameter instead of failing in the first matrix product."""
    p = tmp_path / "m.safetensors"
    spec = spec_for()
    actor = Actor(spec.obs_dim - 1, [256, 256], 0.0)
    meta = {"algo": "cpo", "spec": dataclasses.asdict(spec), "net": {"hidden": [256, 256]}}
    save_model(p, actor, meta)
    with pytest.raises(ModelError, match=r"net\.0\.weight is \(256, \d+\), the network needs"):
        read_actor_mean(p, spec, [256, 256])
    state, _ = read_model(p)
    del state["log_std"]
    write_model_file(p, state, meta)
    with pytest.raises(ModelError, match="no parameter log_std"):
        read_actor_mean(p, spec, [256, 256])


def test_a_model_of_the_torch_format_converts_to_the_same_weights(tmp_path: Path):
    """Model files of the earlier format (a pickled state dict with its metadata) still load,
    and ``zenav models convert`` rewrites one with the same tensors and metadata, noting it."""
    spec = spec_for()
    actor = Actor(spec.obs_dim, [256, 256], -0.5)
    meta = {"algo": "cpo", "spec": dataclasses.asdict(spec), "net": {"hidden": [256, 256]}}
    old = tmp_path / "m.pt"
    torch.save({"state_dict": actor.state_dict(), "meta": meta}, old)
    r = subprocess.run(
        [sys.executable, "-m", "zenav.cli", "models", "convert", str(old)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    state, got = read_model(tmp_path / "m.safetensors")
    assert {k: v for k, v in got.items() if k != "converted"} == meta
    assert got["converted"]["from"] == "m.pt" and len(got["converted"]["sha256"]) == 64
    assert json.loads((tmp_path / "m.json").read_text()) == got
    for k, v in actor.state_dict().items():
        assert np.array_equal(state[k], v.numpy()), k
    x = np.random.default_rng(1).normal(size=(8, spec.obs_dim)).astype(np.float32)
    mean, _ = read_actor_mean(tmp_path / "m.safetensors", spec, [256, 256], "cpo")
    np.testing.assert_array_equal(mean(x), read_actor_mean(old, spec, [256, 256], "cpo")[0](x))


def test_action_mapping_covers_the_command_range():
    cmd = to_command(np.array([[-1, -1], [1, 1], [3, -3], [0, 0]]), 0.0, 0.8, 2.0)
    np.testing.assert_allclose(cmd, [[0, -2], [0.8, 2], [0.8, -2], [0.4, 0]])


# -- the shipped models -----------------------------------------------------------------------

EMPTY_ROOM = {
    "name": "empty",
    "bounds": [0, 0, 10, 10],
    "walls": [[[0, 0], [10, 0], [10, 10], [0, 10], [0, 0]]],
    "tasks": [{"start": [3, 5, 0.0], "goal": [7, 5]}],
}


@pytest.mark.parametrize("algo", ["cpo", "ppo"])
def test_shipped_model_reaches_a_subgoal_4m_away_in_an_empty_room(algo: str):
    lcfg = dataclasses.replace(load_lowlevel_config(), policy=algo)
    policy = make_motion_policy(lcfg, PCFG)
    world = make_world("fast", scenario_from_dict(EMPTY_ROOM, "test"))
    world.reset(0, task=0)
    perc = Perception(PCFG)
    rb = world.robot
    policy.reset()
    for _ in range(200):
        out = perc.process_lidar(world.scan(), rb)
        x, y, yaw, v, w = world.odom()
        if math.hypot(7 - x, 5 - y) < 0.4:
            break
        sub = subgoal_in_robot_frame((x, y, yaw), 7.0, 5.0)
        world.step(*policy.act(LowLevelObs(out.ranges, out.pooled, out.points, v, w, sub)))
    x, y, *_ = world.odom()
    assert math.hypot(7 - x, 5 - y) < 0.4, f"ended at ({x:.2f}, {y:.2f})"
    assert world.collisions == 0


@pytest.mark.parametrize("algo", ["cpo", "ppo"])
def test_deployed_numpy_forward_equals_the_torch_actor(algo: str):
    policy = make_motion_policy(dataclasses.replace(load_lowlevel_config(), policy=algo), PCFG)
    assert isinstance(policy, LearnedPolicy)
    x = np.random.default_rng(0).normal(size=(64, policy.spec.obs_dim)).astype(np.float32)
    actor = load_actor(policy.path, policy.spec, load_lowlevel_config().hidden, algo)
    with torch.no_grad():
        want = actor(torch.from_numpy(x)).numpy()
    got = policy.mean(x)
    assert got.dtype == np.float32 and got.shape == want.shape
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-5)


def test_learned_policy_refuses_a_nan_observation():
    policy = make_motion_policy(dataclasses.replace(load_lowlevel_config(), policy="cpo"), PCFG)
    pooled = np.full(36, 6.0, np.float32)
    obs = LowLevelObs(
        np.zeros(0, np.float32), pooled, np.zeros((0, 2), np.float32), math.nan, 0.0, (1.0, 0.0)
    )
    with pytest.raises(ValueError, match="non-finite"):
        policy.act(obs)


def circles_scan(circles: list[tuple[float, float, float]], pose: tuple[float, float, float]):
    """Policy-geometry ranges from ``pose`` to circles (x, y, r) in the odom frame (inf: none)."""
    return circle_ranges(PCFG.angles(), circles, pose, range_max=PCFG.range_max)


@pytest.mark.parametrize("detector", ["track", "freespace"])
def test_crowd_switch_sees_a_walker_not_the_furniture_the_robot_passes(detector: str):
    cfg = CrowdConfig(models={"cpo": "x"}, detector=detector)
    switch = CrowdSwitch(cfg, PCFG)
    legs = [(x, 0.8, 0.04) for x in np.arange(0.5, 6.0, 0.45)]  # a row of chair legs
    legs += [(x, -1.0, 0.25) for x in (1.5, 3.5)]  # and two bins on the other side
    for k in range(60):  # the robot drives past them at 0.8 m/s
        pose = (0.08 * k, 0.0, 0.0)
        assert not switch.update(circles_scan(legs, pose), pose, 0.1 * k), f"tick {k}"
    switch.reset()
    on = []
    for k in range(90):  # the robot stands; a person crosses 2 m ahead at 1 m/s
        stamp = 0.1 * k
        person = (2.0, -1.5 + 1.0 * stamp, 0.25)
        on.append(switch.update(circles_scan([person], (0.0, 0.0, 0.0)), (0.0, 0.0, 0.0), stamp))
    first = on.index(True)
    if detector == "track":  # not before the person has walked min_travel from where first seen
        assert 0.1 * first >= cfg.min_travel / 1.0 - 0.1
    else:  # as soon as there is a scan lag ticks old to compare with
        assert first == cfg.lag
    last = len(on) - 1 - on[::-1].index(True)
    assert all(on[first : last + 1])  # on throughout once on
    # beyond d_s (3 m) for y > 2.24, i.e. from t = 3.74 s: off once hold_s has passed after that
    assert 3.74 + cfg.hold_s <= 0.1 * (last + 1) <= 3.74 + cfg.hold_s + 0.5


def test_learned_policy_takes_the_crowd_models_action_while_the_switch_is_on(monkeypatch):
    lcfg = dataclasses.replace(load_lowlevel_config(), policy="cpo")
    assert lcfg.crowd.models.get("cpo"), "the shipped config names a crowd model for cpo"
    policy = make_motion_policy(lcfg, PCFG)
    assert isinstance(policy, LearnedPolicy) and reads_scan(lcfg)
    assert policy.crowd is not None
    crowd_mean, switch = policy.crowd
    pooled = np.full(36, 6.0, np.float32)
    obs = LowLevelObs(
        circles_scan([], (0.0, 0.0, 0.0)),
        pooled,
        np.zeros((0, 2), np.float32),
        0.3,
        0.0,
        (2.0, 1.0),
    )
    got = {}
    for on in (False, True):
        monkeypatch.setattr(switch, "update", lambda *a, on=on: on)
        policy.reset()
        got[on] = policy.act(obs)
    hist = policy.history.obs()
    for on, mean in ((False, policy.mean), (True, crowd_mean)):
        want = to_command(mean(hist), lcfg.v_min, policy.spec.v_max, policy.spec.w_max)[0]
        np.testing.assert_allclose(got[on], want, atol=1e-6)
    assert not np.allclose(got[False], got[True]), "two different models, two actions"


def test_crowd_switch_prepared_early_gives_the_ticks_act_alone_gives():
    """``prepare`` (the service runs it once scan and odometry are in) then ``act`` gives the
    commands ``act`` alone gives, tick for tick, with a walker switching the crowd model on; a
    reset between the two discards what was prepared."""
    lcfg = dataclasses.replace(load_lowlevel_config(), policy="cpo")
    alone, early = make_motion_policy(lcfg, PCFG), make_motion_policy(lcfg, PCFG)
    assert isinstance(early, LearnedPolicy) and early.crowd is not None
    pose = (0.0, 0.0, 0.0)
    on = 0
    for tick in range(16):
        r = circles_scan([(2.0, -1.5 + 0.12 * tick, 0.25)], pose)
        out = Perception(PCFG).process_lidar(r, load_robot("sim"))
        obs = LowLevelObs(
            out.ranges, out.pooled, out.points, 0.1, 0.0, (3.0, 0.0), pose, 0.1 * tick
        )
        early.prepare(obs.ranges, pose, obs.stamp)
        if tick == 8:  # a new goal between the scan and the tick: the history starts over
            early.reset()
            alone.reset()
        assert early.act(obs) == alone.act(obs)
        on += int(early.crowd[1].active)
    assert on > 0, "a person crossing 2 m ahead and the crowd switch never on"


def test_crowd_switch_behind_acts_on_the_earlier_scans_then_looks():
    """Real time (``switch_behind``): ``act`` reads the switch as the scans before the tick
    left it and ``prepare`` looks at the tick's scan after the command. Each tick's command is
    the one ``act`` alone gives whenever the switch stands the same for both, and the walker
    turns the crowd model on a tick later."""
    lcfg = dataclasses.replace(load_lowlevel_config(), policy="cpo")
    alone, behind = make_motion_policy(lcfg, PCFG), make_motion_policy(lcfg, PCFG)
    assert isinstance(behind, LearnedPolicy) and behind.crowd is not None
    assert isinstance(alone, LearnedPolicy) and alone.crowd is not None
    behind.switch_behind = True
    pose = (0.0, 0.0, 0.0)
    on_alone, on_behind = [], []
    for tick in range(16):
        r = circles_scan([(2.0, -1.5 + 0.12 * tick, 0.25)], pose)
        out = Perception(PCFG).process_lidar(r, load_robot("sim"))
        obs = LowLevelObs(
            out.ranges, out.pooled, out.points, 0.1, 0.0, (3.0, 0.0), pose, 0.1 * tick
        )
        on_behind.append(behind.crowd[1].held(obs.stamp))  # before this tick's scan
        got = behind.act(obs)
        behind.prepare(obs.ranges, pose, obs.stamp)
        want = alone.act(obs)
        on_alone.append(alone.crowd[1].active)
        assert (got == want) == (on_behind[-1] == on_alone[-1])  # two models, two commands
    first = on_alone.index(True)
    assert not on_behind[first] and on_behind[first + 1]
    assert on_behind[1:] == on_alone[:-1]  # a tick behind, the walker in view throughout


@pytest.mark.parametrize("movers_is", ["model", "crowd model"])
def test_a_model_with_mover_flags_runs_beside_one_without(movers_is: str):
    """The kept mover-flag model as the policy's model beside the crowd model, or as the crowd
    model beside the shipped one: the history carries the flags (they fire for a person
    crossing ahead), and each model reads its own layout of it."""
    base = load_lowlevel_config()
    movers, other = "models/lowlevel_cpo_movers.safetensors", base.models["cpo"]
    if movers_is == "model":
        other = base.crowd.models["cpo"]
    main, crowd = (movers, other) if movers_is == "model" else (other, movers)
    lcfg = dataclasses.replace(
        base,
        policy="cpo",
        models={**base.models, "cpo": main},
        crowd=dataclasses.replace(base.crowd, models={"cpo": crowd}),
        recovery=dataclasses.replace(base.recovery, enabled=False),
    )
    policy = make_motion_policy(lcfg, PCFG)
    assert isinstance(policy, LearnedPolicy) and policy.crowd is not None and reads_scan(lcfg)
    assert policy.frame_spec.movers and policy.spec.movers == (movers_is == "model")
    k = policy.frame_spec.sectors
    flagged = 0
    pose = (0.0, 0.0, 0.0)
    for tick in range(12):
        person = (2.0, -1.5 + 0.1 * tick, 0.25)
        r = circles_scan([person], pose)
        out = Perception(PCFG).process_lidar(r, load_robot("sim"))
        obs = LowLevelObs(
            out.ranges, out.pooled, out.points, 0.0, 0.0, (3.0, 0.0), pose, 0.1 * tick
        )
        v, w = policy.act(obs)
        flagged += int(policy.history.buf[0, 0, 3 * k + 5 :].any())
        on = policy.crowd[1].active
        mean, dim = (
            (policy.crowd[0], policy.crowd_dim) if on else (policy.mean, policy.spec.frame_dim)
        )
        x = policy.history.buf[:, :, :dim].reshape(1, -1)
        want = to_command(mean(x), 0.0, policy.spec.v_max, policy.spec.w_max)[0]
        np.testing.assert_allclose((v, w), want, atol=1e-6)
    assert flagged > 0, "a person crossing 2 m ahead and no sector flagged"


def test_crowd_switch_freespace_ignores_a_static_scene_seen_while_turning_and_driving():
    """Returns of static objects never lie where an earlier scan saw through, whatever the
    robot's motion between the two scans; a bin that rolls in does."""
    cfg = CrowdConfig(models={"cpo": "x"}, detector="freespace")
    switch = CrowdSwitch(cfg, PCFG)
    scene = [(1.2, 0.3, 0.2), (2.0, -0.9, 0.05), (0.4, 1.5, 0.3), (-1.5, -1.0, 0.4)]
    for k in range(40):  # a curve: forward 0.06 m and 0.15 rad a tick
        pose = (0.5 * math.sin(0.15 * k), 0.5 - 0.5 * math.cos(0.15 * k), 0.15 * k)
        assert not switch.update(circles_scan(scene, pose), pose, 0.1 * k), f"tick {k}"
    switch.reset()
    for k in range(10):  # standing; a bin rolls toward the robot at 0.6 m/s
        bin_ = (2.5 - 0.06 * k, 0.0, 0.3)
        on = switch.update(circles_scan([bin_], (0.0, 0.0, 0.0)), (0.0, 0.0, 0.0), 0.1 * k)
    assert on


def test_crowd_switch_refuses_a_scan_of_the_wrong_size():
    switch = CrowdSwitch(CrowdConfig(models={"cpo": "x"}), PCFG)
    with pytest.raises(ValueError, match="crowd switch: scan of 0 beams"):
        switch.update(np.zeros(0), (0.0, 0.0, 0.0), 0.0)


def _patience_ticks(pat, clock, ticks, goal=(5.0, 0.0), speed=0.0, on=True, dt=0.1):
    """Drive ``pat`` for ``ticks`` ticks from the origin toward ``goal`` at ``speed`` [m/s]
    along x, ``clock[0]`` the time [s] (advanced); the crowd model's charge each tick."""
    start, out = (0.0, 0.0), []
    for k in range(ticks):
        x = start[0] + speed * dt * k
        obs = LowLevelObs(
            np.zeros(0),
            np.zeros(0),
            np.zeros((0, 2)),
            0.0,
            0.0,
            (goal[0] - x, goal[1] - start[1]),
            (x, start[1], 0.0),
            clock[0],
        )
        out.append(pat.crowd(on, obs))
        clock[0] += dt
    return out


def test_crowd_patience_hands_a_frozen_robot_to_the_shipped_model_for_a_while():
    """patience_s: a robot that has not come patience_progress nearer its sub-goal in
    patience_s of the crowd model's charge is driven by the shipped model for bold_s, then the
    crowd model has charge again; progress, a new sub-goal, or the switch off restart the
    count; 0 never hands over."""
    from zenav.policy.lowlevel import Patience

    cfg = CrowdConfig(models={"cpo": "x"}, patience_s=2.0, patience_progress=0.5, bold_s=1.0)
    pat, t = Patience(cfg), [0.0]
    got = _patience_ticks(pat, t, 45)  # frozen: 20 ticks in charge, 10 bold, 20 in charge ...
    assert got[:20] == [True] * 20 and got[20:30] == [False] * 10 and got[30:45] == [True] * 15
    pat.reset()
    assert all(_patience_ticks(pat, t, 60, speed=0.3))  # 0.6 m in 2 s: progress, never bold
    pat.reset()
    held = _patience_ticks(pat, t, 15) + _patience_ticks(pat, t, 15, goal=(5.0, 3.0))
    assert all(held)  # a new sub-goal after 1.5 s: the count starts again
    pat.reset()
    paused = _patience_ticks(pat, t, 15) + _patience_ticks(pat, t, 5, on=False)
    assert paused + _patience_ticks(pat, t, 15) == [True] * 15 + [False] * 5 + [True] * 15
    off = Patience(dataclasses.replace(cfg, patience_s=0.0))
    assert all(_patience_ticks(off, t, 100))
    with pytest.raises(ValueError, match="patience_s"):
        CrowdConfig(patience_s=-1.0)


# -- recovery -----------------------------------------------------------------------------------


def test_recovery_turns_a_pinned_robot_free():
    """A policy that always pushes straight ahead, touching a crate: the recovery notices the
    stall, turns in place toward the free side, and the robot drives away."""
    from zenav.policy.recovery import Recovery, RecoveryConfig

    room = {
        "name": "crate",
        "bounds": [0, 0, 10, 10],
        "walls": [[[0, 0], [10, 0], [10, 10], [0, 10], [0, 0]]],
        "cylinders": [{"center": [5.5, 5.0], "radius": 0.3}],
        "tasks": [{"start": [5.0, 5.0, 0.3], "goal": [9, 5]}],  # touching, facing it
    }
    world = make_world("fast", scenario_from_dict(room, "test"))
    world.reset(0, task=0)
    perc = Perception(PCFG)
    k = PCFG.pool
    rec = Recovery(RecoveryConfig(), PCFG.angles()[k // 2 :: k])
    rb = world.robot
    start = world.pose[:2].copy()
    for _ in range(120):
        out = perc.process_lidar(world.scan(), rb)
        world.step(*rec.filter((0.6, 0.0), world.odom()[3], out.pooled))
    assert rec.count >= 1
    assert np.hypot(*(world.pose[:2] - start)) > 1.0, "still pinned"
    assert not RecoveryConfig(enabled=False).enabled or Recovery(
        RecoveryConfig(enabled=False), PCFG.angles()[k // 2 :: k]
    ).filter((0.6, 0.0), 0.0, np.full(36, 0.3)) == (0.6, 0.0)


def test_recovery_frees_a_robot_the_safety_filter_holds_still():
    """The same pushing policy behind the safety filter, a cone ahead and not yet touched: the
    filter stops the robot short of it, so the wheels stall without contact. The configured
    recovery must count that as stuck too (robot and filter would otherwise hold each other
    forever, as on the test site) and turn it free, with no collision."""
    from zenav.policy.lowlevel import load_lowlevel_config
    from zenav.policy.recovery import Recovery
    from zenav.safety.core import SafetyFilter, load_safety_config

    room = {
        "name": "cone",
        "bounds": [0, 0, 10, 10],
        "walls": [[[0, 0], [10, 0], [10, 10], [0, 10], [0, 0]]],
        "cylinders": [{"center": [5.6, 5.0], "radius": 0.3}],
        "tasks": [{"start": [4.6, 5.0, 0.2], "goal": [9, 5]}],  # 0.5 m short, facing it
    }
    world = make_world("fast", scenario_from_dict(room, "test"))
    world.reset(0, task=0)
    perc = Perception(PCFG)
    k = PCFG.pool
    rec = Recovery(load_lowlevel_config().recovery, PCFG.angles()[k // 2 :: k])
    safety = SafetyFilter(load_safety_config())
    angles = PCFG.angles()
    start = world.pose[:2].copy()
    for _ in range(200):
        out = perc.process_lidar(world.scan(), world.robot)
        x, y, yaw, v, _ = world.odom()
        cmd = rec.filter((0.6, 0.0), v, out.pooled)
        t = world.time
        verdict = safety.step(cmd[0], cmd[1], t, out.ranges, angles, (x, y, yaw), t, t)
        world.step(verdict.v, verdict.w)
    assert safety.interventions > 0 and rec.count >= 1
    assert np.hypot(*(world.pose[:2] - start)) > 1.0, "held still in front of the cone"
    assert world.collisions == 0


@pytest.mark.parametrize(
    "path",
    sorted(str(p) for p in Path("config/train").glob("lowlevel_*.yaml") if "_env" not in p.name),
)
def test_every_low_level_training_config_loads_with_its_env(path: str):
    """The tried recipes in config/train stay runnable: each loads, validates, and names an env
    config that loads too (a typo in a field is a ConfigError at load)."""
    cfg = load_train_config(path)
    validate_with_env(cfg, load_env_config(cfg.env))


def test_cross_fitting_needs_two_envs_to_split(tmp_path: Path):
    with pytest.raises(ValueError, match="num_envs >= 2"):
        Trainer(tiny_cfg("cpo", tmp_path, cross_fit=True), small_env_cfg(1))
