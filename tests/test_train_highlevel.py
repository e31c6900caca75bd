"""The learned high-level policy: the sub-goal env and its oracle check, masks in acting and
in the double-DQN target, hindsight relabelling, the DQfD margin, a tiny trainer run, model
files, and the shipped model inside the hierarchy."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env

from zenav.config import project_path
from zenav.errors import ConfigError, ModelError
from zenav.eval.runner import load_eval_config, make_stack, run_episode
from zenav.perception.core import load_perception_config
from zenav.planning.ddqn import MASKED_Q, DDQNPolicy, HighLevelSpec, NumpyQNet
from zenav.planning.highlevel import (
    TRAIL_PAD,
    HighLevel,
    HighLevelObs,
    load_highlevel_config,
    make_subgoal_policy,
    trail_points,
)
from zenav.planning.oracle import Oracle, load_oracle_config
from zenav.planning.qnet import QNet, load_qnet, masked
from zenav.policy.nets import save_model, state_arrays
from zenav.sim.world import make_world
from zenav.train.highlevel import (
    Learner,
    Recorder,
    Replay,
    Trainer,
    explore,
    load_dqn_config,
    make_batch,
    oracle_chooser,
    random_chooser,
    train,
)
from zenav.train.highlevel import run_episode as hl_episode
from zenav.train.highlevel_env import HighLevelEnv, load_hl_env_config
from zenav.worlds.scenario import load_scenario

PCFG = load_perception_config()
ENV_CFG = dataclasses.replace(load_hl_env_config(), maps=16)


def spec() -> HighLevelSpec:
    cfg = load_dqn_config()
    return HighLevelSpec.make(
        PCFG, ENV_CFG.history, ENV_CFG.goal_scale, cfg.channels, goal_sigma=cfg.goal_sigma
    )


def tiny_dqn_cfg(tmp: Path, base: str = "config/train/highlevel.yaml", **over: object):
    """A training config for a run of seconds: 40 decisions, a handful of demonstrations."""
    tiny = {
        "total_steps": 40,
        "demo_episodes": 4,
        "pretrain_updates": 10,
        "learning_starts": 10,
        "eval_every": 20,
        "eval_episodes": 3,
        "checkpoint_every": 20,
        "threads": 1,
        "run_dir": str(tmp / "run"),
        "model": str(tmp / "m.safetensors"),
    }
    return dataclasses.replace(load_dqn_config(base), **{**tiny, **over})  # type: ignore[arg-type]


def oracle_episode(env: HighLevelEnv, seed: int, demo: bool = True):
    obs, _ = env.reset(seed=seed)
    rec = Recorder(env, obs, demo=demo)
    choose = oracle_chooser(env)
    while True:
        a = choose(obs)
        obs, r, term, trunc, info = env.step(a)
        rec.add(a, obs, r, term, info)
        if term or trunc:
            return rec, term


# -- env --------------------------------------------------------------------------------------


def test_gymnasium_env_checker_passes():
    check_env(HighLevelEnv(ENV_CFG), skip_render_check=True)


def test_env_is_seeded():
    a, b = HighLevelEnv(ENV_CFG), HighLevelEnv(ENV_CFG)
    oa, _ = a.reset(seed=4)
    ob, _ = b.reset(seed=4)
    for k in oa:
        np.testing.assert_array_equal(oa[k], ob[k])
    act = int(np.flatnonzero(oa["mask"])[0])
    ra, rb_ = a.step(act), b.step(act)
    assert ra[1] == rb_[1] and np.array_equal(ra[0]["lomaps"], rb_[0]["lomaps"])


def test_oracle_solves_generated_episodes_and_random_does_not():
    """DESIGN's env check: the greedy A* oracle over allowed sectors must succeed >= 95 %."""
    env = HighLevelEnv(ENV_CFG)
    res = [hl_episode(env, oracle_chooser(env), s) for s in range(40)]
    sr = np.mean([r[0] for r in res])
    assert sr >= 0.95, f"oracle SR {sr:.2f}: env, mask or reward broken"
    rand = [hl_episode(env, random_chooser(env), s) for s in range(20)]
    assert np.mean([r[1] for r in rand]) > np.mean([r[1] for r in res])  # more sub-goals


def test_step_reward_terms():
    env = HighLevelEnv(ENV_CFG)
    obs, _ = env.reset(seed=1)
    assert env.field is not None and env.world is not None
    d0 = env.field.value(*env.world.pose[:2])
    a = env.oracle_action()
    _, r, term, _, info = env.step(a)
    d1 = env.field.value(*info["pose"][:2])
    cfg = env.cfg
    expect = cfg.step_reward + cfg.progress_weight * (d0 - d1) + (cfg.arrival_reward if term else 0)
    assert not info["bad"] and r == pytest.approx(expect)
    # a masked (disallowed) sector is a bad sub-goal
    obs, _ = env.reset(seed=2)
    blocked = np.flatnonzero(obs["mask"] == 0)
    assert len(blocked)
    _, r, *_, info = env.step(int(blocked[0]))
    assert info["bad"] and r <= cfg.bad_reward + 10


# -- masks ------------------------------------------------------------------------------------


def test_acting_respects_the_mask():
    learner = Learner(load_dqn_config(), ENV_CFG, spec())
    env = HighLevelEnv(ENV_CFG)
    rng = np.random.default_rng(0)
    for s in range(4):
        obs, _ = env.reset(seed=s)
        for eps in (0.0, 1.0):
            for _ in range(5):
                a = explore(learner, obs, eps, rng)
                assert obs["mask"][a], f"chose masked sector {a}"
        obs["mask"][:] = 0
        obs["mask"][7] = 1
        assert learner.act(obs) == 7


def test_masked_fill_is_finite_and_empty_masks_keep_all():
    q = torch.tensor([[1.0, 5.0, 2.0], [3.0, 1.0, 0.0]])
    m = masked(q, torch.tensor([[True, False, True], [False, False, False]]))
    assert m[0].tolist() == [1.0, MASKED_Q, 2.0] and m[1].tolist() == q[1].tolist()
    assert torch.isfinite(m).all() and int(m[0].argmax()) == 2


def test_double_dqn_target_uses_the_next_states_mask():
    learner = Learner(load_dqn_config(), ENV_CFG, spec())
    env = HighLevelEnv(ENV_CFG)
    rec, _ = oracle_episode(env, 3, demo=False)
    ep = rec.finish(np.random.default_rng(0), 0)
    b = make_batch([(ep, 0)], ENV_CFG, 0.0, np.random.default_rng(0), learner.cfg.gamma)
    with torch.no_grad():
        q_next = learner.q(b.next_maps, b.next_goal)[0]
        allowed = np.flatnonzero(b.next_mask[0].numpy())
        best = int(allowed[int(np.argmax(q_next.numpy()[allowed]))])
        expect = (
            b.reward[0]
            + learner.cfg.gamma
            * (1 - b.done[0])
            * learner.target(b.next_maps, b.next_goal)[0, best]
        )
        # recompute the learner's TD target through its loss: TD error of the taken action
        qa = learner.q(b.maps, b.goal)[0, b.action[0]]
        _, td, _ = learner.losses(b)
    assert float(td) == pytest.approx(
        float(torch.nn.functional.smooth_l1_loss(qa, expect)), rel=1e-5
    )


# -- hindsight ----------------------------------------------------------------------------------


@pytest.mark.parametrize("path_cost", [0.0, 0.7])
def test_relabelled_rewards_and_done_flags_are_recomputed_for_the_new_goal(path_cost: float):
    """For every hindsight goal: the paper's reward (and, with ``path_cost``, minus the metres
    between the two decision points) and the done flag the env would have given."""
    cfg = dataclasses.replace(ENV_CFG, path_cost=path_cost)
    env = HighLevelEnv(cfg)
    for seed in range(10):
        rec, _ = oracle_episode(env, seed)
        if len(rec.actions) >= 3:
            break
    ep = rec.finish(np.random.default_rng(0), her_goals=8)
    grid = env.map(env.map_index).grid
    rng = np.random.default_rng(1)
    for t in range(ep.length):
        future = np.flatnonzero(ep.her_index > t)
        if not len(future):
            continue
        b = make_batch([(ep, t)] * 20, cfg, 1.0, rng, load_dqn_config().gamma)
        own = ENV_CFG.step_reward + ENV_CFG.bad_reward * ep.bad[t]  # the env's, own goal
        moved = math.hypot(*(ep.poses[t + 1, :2] - ep.poses[t, :2]))
        if not ep.dones[t]:
            f = env.field
            d0, d1 = f.value(*ep.poses[t, :2]), f.value(*ep.poses[t + 1, :2])
            own += ENV_CFG.progress_weight * (d0 - d1) - path_cost * moved
            assert float(ep.rewards[t]) == pytest.approx(own, abs=1e-6)
        for g in future:
            goal = ep.poses[ep.her_index[g], :2]
            f = grid.distance_field(*goal)
            d0, d1 = f.value(*ep.poses[t, :2]), f.value(*ep.poses[t + 1, :2])
            done = env.reached(ep.poses[t + 1], goal, ep.lomaps[t + 1])
            r = ENV_CFG.step_reward + ENV_CFG.progress_weight * (d0 - d1)
            r += ENV_CFG.bad_reward * ep.bad[t] + ENV_CFG.arrival_reward * done
            r -= path_cost * moved
            dx, dy = goal - ep.poses[t, :2]
            feat = [min(math.hypot(dx, dy) / ENV_CFG.goal_scale, 1.0)]
            rows = [
                i
                for i in range(20)
                if abs(float(b.goal[i, 0]) - feat[0]) < 1e-6 and not bool(b.expert[i])
            ]
            for i in rows:
                assert float(b.reward[i]) == pytest.approx(r, abs=1e-4)
                assert bool(b.done[i]) == done
        if ep.her_index[future[0]] == t + 1:  # the goal is where the robot got: reached
            assert ep.her_reached[future[0], t + 1]


def test_n_step_targets_sum_discounted_rewards_up_to_the_goal_or_the_end():
    """n_step 3: each item sums up to three of the episode's rewards with their discounts and
    bootstraps from the state after them with gamma ** 3; it stops at the goal (no
    bootstrap) and at the episode's end (the last state bootstraps, as for a cut-off)."""
    env = HighLevelEnv(ENV_CFG)
    for seed in range(20):
        rec, reached = oracle_episode(env, seed)
        if reached and len(rec.actions) >= 4:
            break
    ep = rec.finish(np.random.default_rng(0), her_goals=0)
    T, gamma = ep.length, 0.5
    b = make_batch([(ep, t) for t in range(T)], ENV_CFG, 0.0, np.random.default_rng(0), gamma, 3)
    one = make_batch([(ep, t) for t in range(T)], ENV_CFG, 0.0, np.random.default_rng(0), gamma)
    for t in range(T):
        m = min(3, T - t)
        expect = sum(gamma**i * ep.rewards[t + i] for i in range(m))
        assert float(b.reward[t]) == pytest.approx(expect, abs=1e-4)
        assert float(b.discount[t]) == pytest.approx(0.0 if t + m == T else gamma**m)
        assert bool(b.done[t]) == (t + m == T)  # the episode ends at its goal
        nxt = t + m
        assert torch.equal(b.next_mask[t], torch.from_numpy(ep.masks[nxt]))
        # one step is the plain target
        assert float(one.reward[t]) == pytest.approx(ep.rewards[t], abs=1e-4)
        assert float(one.discount[t]) == pytest.approx(0.0 if ep.dones[t] else gamma)


def test_fine_tuning_starts_from_the_init_model_and_records_it(tmp_path: Path):
    cfg = tiny_dqn_cfg(
        tmp_path,
        "config/train/highlevel_trail.yaml",
        total_steps=20,
        pretrain_updates=0,
        n_step=3,
        init="models/highlevel_ddqn_trail.safetensors",
    )
    env_cfg = dataclasses.replace(load_hl_env_config(cfg.env), maps=16)
    tr = Trainer(cfg, env_cfg)
    start = load_qnet(project_path(cfg.init), tr.spec, cfg.hidden).state_dict()
    for k, v in tr.learner.q.state_dict().items():
        assert torch.equal(v, start[k]) and torch.equal(tr.learner.target.state_dict()[k], v)
    meta = json.loads(
        train(cfg, env_cfg, progress=False, references=False).with_suffix(".json").read_text()
    )
    first = json.loads(project_path(cfg.init).with_suffix(".json").read_text())
    assert meta["init"]["model"] == cfg.init and meta["init"]["steps"] == first["steps"]
    assert meta["steps_from_scratch"] == 20 + first["steps"]
    with pytest.raises(ModelError):  # a model of another layout is refused, not loaded
        Trainer(dataclasses.replace(cfg, init="models/highlevel_ddqn.safetensors"), env_cfg)


def test_margin_pretraining_ranks_the_experts_sector_first():
    cfg = dataclasses.replace(load_dqn_config(), demo_episodes=8, her_p=0.0, threads=1)
    tr = Trainer(cfg, ENV_CFG)
    tr.collect_demos(progress=False)
    items = [(ep, t) for ep in tr.demos.episodes for t in range(ep.length)]
    b = make_batch(items, ENV_CFG, 0.0, np.random.default_rng(0), cfg.gamma)

    def agreement() -> float:
        with torch.no_grad():
            q = masked(tr.learner.q(b.maps, b.goal), b.mask)
        return float((q.argmax(1) == b.action).float().mean())

    before = agreement()
    for _ in range(300):
        tr.learner.update(tr.sample(32))
    after = agreement()
    assert before < 0.3 and after >= 0.9, f"expert's sector first: {before:.0%} -> {after:.0%}"


def test_replay_drops_oldest_episodes_past_capacity():
    env = HighLevelEnv(ENV_CFG)
    rep = Replay(capacity=6)
    for s in range(5):
        rec, _ = oracle_episode(env, s)
        rep.add(rec.finish(np.random.default_rng(s), 0))
    assert rep.size <= 6 + max(e.length for e in rep.episodes)
    assert all(0 <= t < e.length for e, t in rep.sample(50, np.random.default_rng(0)))


# -- trainer and model files -------------------------------------------------------------------


def test_tiny_training_run_exports_and_resumes(tmp_path: Path):
    cfg = tiny_dqn_cfg(tmp_path)
    path = train(cfg, ENV_CFG, progress=False, references=False)
    meta = json.loads(path.with_suffix(".json").read_text())
    assert meta["algo"] == "ddqn" and meta["steps"] == 40 and meta["updates"] > 10
    for k in ("config_hash", "wall_time_s", "seed", "eval", "date", "spec"):
        assert k in meta
    net = load_qnet(path, spec(), cfg.hidden)
    assert isinstance(net, QNet)
    assert list((tmp_path / "run" / "tb").glob("events.out.tfevents.*"))  # TensorBoard too
    longer = dataclasses.replace(cfg, total_steps=60)
    meta2 = json.loads(
        train(longer, ENV_CFG, resume=True, progress=False, references=False)
        .with_suffix(".json")
        .read_text()
    )
    assert meta2["steps"] == 60


def test_model_that_does_not_match_is_refused(tmp_path: Path):
    s = spec()
    other = dataclasses.replace(s, history=2)
    net = QNet(other, 256)
    p = tmp_path / "m.safetensors"
    save_model(p, net, {"algo": "ddqn", "spec": dataclasses.asdict(other), "net": {"hidden": 256}})
    with pytest.raises(ModelError, match="history: model 2, config 4"):
        load_qnet(p, s, 256)


def test_a_model_of_the_other_level_is_refused_by_its_kind() -> None:
    """The shipped models swapped, as the deployed stack loads them: each is refused as a
    model of the other level, not field by field."""
    with pytest.raises(ModelError, match="a lowlevel model \\(cpo\\), where a highlevel model"):
        make_stack("ddqn", "cpo", highlevel_model="models/lowlevel_cpo.safetensors")
    with pytest.raises(ModelError, match="a highlevel model \\(ddqn\\), where a lowlevel model"):
        make_stack("direct", "cpo", lowlevel_model="models/highlevel_ddqn.safetensors")


def test_goal_plane_peaks_at_the_goal_or_where_it_leaves_the_map(tmp_path: Path):
    """With goal_sigma > 0 the goal is drawn as a plane: its peak is the goal's cell, or the
    map's edge along the goal's bearing for a goal beyond; models keep their plane setting."""
    s = dataclasses.replace(spec(), goal_sigma=0.5)
    net = QNet(s, 64)
    res, n = s.lomap_resolution, s.lomap_size
    half = n * res / 2
    for d, th in ((3.0, 0.0), (2.0, 2.0), (15.0, -1.0)):
        g = torch.tensor([[min(d / s.goal_scale, 1.0), math.cos(th), math.sin(th)]])
        plane = net.goal_plane(g)[0, 0]
        i, j = np.unravel_index(int(plane.argmax()), plane.shape)
        r = min(d, half)
        assert abs((i + 0.5 - n / 2) * res - r * math.cos(th)) <= res
        assert abs((j + 0.5 - n / 2) * res - r * math.sin(th)) <= res
    assert net(torch.zeros(2, 2 * s.history, n, n), torch.zeros(2, 3)).shape == (2, s.sectors)
    p = tmp_path / "m.safetensors"
    save_model(p, net, {"algo": "ddqn", "spec": dataclasses.asdict(s), "net": {"hidden": 64}})
    with pytest.raises(ModelError, match=r"goal_sigma: model 0\.5, config 0\.0"):
        load_qnet(p, dataclasses.replace(s, goal_sigma=0.0), 64)
    load_qnet(p, s, 64)


def test_trail_points_are_the_last_decisions_in_the_robot_frame():
    """Hand-computed: a robot at (1, 2) facing +y sees a point 1 m east of it at (0, -1) and
    one 2 m north at (2, 0); slots beyond the given points are padding, extra points dropped."""
    pose = (1.0, 2.0, math.pi / 2)
    t = trail_points(pose, [(2.0, 2.0), (1.0, 4.0)], 3)
    np.testing.assert_allclose(t[:2], [[0.0, -1.0], [2.0, 0.0]], atol=1e-6)
    assert (t[2] == TRAIL_PAD).all()
    assert trail_points(pose, [(2.0, 2.0), (1.0, 4.0), (0.0, 0.0)], 1).shape == (1, 2)
    assert (trail_points(pose, [], 2) == TRAIL_PAD).all()


def test_trail_plane_peaks_at_the_trail_and_padding_adds_nothing(tmp_path: Path):
    s = dataclasses.replace(spec(), trail=4, trail_sigma=0.5)
    net = QNet(s, 64)
    res, n = s.lomap_resolution, s.lomap_size
    tr = torch.from_numpy(trail_points((0.0, 0.0, 0.0), [(2.0, -1.5)], 4)[None])
    plane = net.trail_plane(tr)[0, 0]
    i, j = np.unravel_index(int(plane.argmax()), plane.shape)
    assert abs((i + 0.5 - n / 2) * res - 2.0) <= res and abs((j + 0.5 - n / 2) * res + 1.5) <= res
    empty = torch.from_numpy(trail_points((0.0, 0.0, 0.0), [], 4)[None])
    assert float(net.trail_plane(empty).max()) == 0.0
    with pytest.raises(ValueError, match="trail"):
        net(torch.zeros(1, 2 * s.history, n, n), torch.zeros(1, 3))
    p = tmp_path / "m.safetensors"
    save_model(p, net, {"algo": "ddqn", "spec": dataclasses.asdict(s), "net": {"hidden": 64}})
    with pytest.raises(ModelError, match="trail: model 4, config 0"):
        load_qnet(p, dataclasses.replace(s, trail=0), 64)


def test_planes_are_the_per_cell_gaussians_exactly():
    """The planes are drawn from per-row and per-column squares (the trainer's hot path); they
    must equal the Gaussians computed cell by cell, float for float, and the network's
    forward pass must equal its head on its inputs (how the trainer shares s′'s planes)."""
    s = dataclasses.replace(spec(), goal_sigma=0.5, trail=6, trail_sigma=0.5)
    net = QNet(s, 64)
    rng = np.random.default_rng(4)
    g = torch.from_numpy(rng.uniform([0, -1, -1], [1, 1, 1], (5, 3)).astype(np.float32))
    tr = torch.from_numpy(rng.uniform(-7, 7, (5, 6, 2)).astype(np.float32))
    half = s.lomap_size * s.lomap_resolution / 2
    r = torch.clamp(g[:, 0] * s.goal_scale, max=half)[:, None, None]
    gx, gy = r * g[:, 1, None, None], r * g[:, 2, None, None]
    goal = torch.exp(-((net.cx - gx) ** 2 + (net.cy - gy) ** 2) / (2 * s.goal_sigma**2))
    assert torch.equal(net.goal_plane(g)[:, 0], goal)
    px, py = tr[:, :, 0, None, None], tr[:, :, 1, None, None]
    d2 = ((net.cx - px) ** 2 + (net.cy - py) ** 2).amin(dim=1)
    assert torch.equal(net.trail_plane(tr)[:, 0], torch.exp(-d2 / (2 * s.trail_sigma**2)))
    maps = torch.from_numpy(
        rng.integers(0, 2, (5, 2 * s.history, s.lomap_size, s.lomap_size)).astype(np.float32)
    )
    assert torch.equal(net(maps, g, tr), net.head(net.inputs(maps, g, tr), g))


def test_replayed_trails_are_the_ones_the_env_showed():
    """The trainer rebuilds each stored state's trail from the episode's poses: it must equal
    the env's own observation of that state, for the state and its successor."""
    cfg = dataclasses.replace(ENV_CFG, trail=5)
    env = HighLevelEnv(cfg)
    obs, _ = env.reset(seed=3)
    rec = Recorder(env, obs, demo=False)
    seen = [obs["trail"]]
    rng = np.random.default_rng(0)
    for _ in range(7):
        a = int(rng.choice(np.flatnonzero(obs["mask"])))
        obs, r, term, trunc, info = env.step(a)
        rec.add(a, obs, r, term, info)
        seen.append(obs["trail"])
        if term or trunc:
            break
    ep = rec.finish(rng, 0)
    b = make_batch([(ep, t) for t in range(ep.length)], cfg, 0.0, rng, load_dqn_config().gamma)
    assert b.trail is not None and b.next_trail is not None
    for t in range(ep.length):
        np.testing.assert_allclose(b.trail[t].numpy(), seen[t], atol=1e-5)
        np.testing.assert_allclose(b.next_trail[t].numpy(), seen[t + 1], atol=1e-5)
    assert ep.length >= 2 and (seen[1][0] != TRAIL_PAD).all() and (seen[1][1] == TRAIL_PAD).all()


def test_planner_shows_its_policy_where_its_decisions_were():
    """HighLevel gives a sub-goal policy the positions of this goal's earlier decisions,
    newest first, as many as its trail; a new goal starts with none."""
    seen: list[tuple] = []

    class Probe:
        def choose(self, obs: HighLevelObs) -> tuple[float, float, int]:
            seen.append(obs.visited)
            return 1.0, 0.0, -1

    cfg = dataclasses.replace(load_highlevel_config(), trail=2, final_leg=False)
    hl = HighLevel(cfg, PCFG, Probe())
    hl.set_goal(20.0, 0.0, 1)
    lomap = np.zeros((PCFG.lomap_size,) * 2, np.uint8)
    mask = np.ones(PCFG.sectors, bool)
    for k, x in enumerate((0.0, 1.0, 2.0, 3.0)):
        hl.step(float(k), (x, 0.0, 0.0), lomap, mask, 1.5)
    assert seen == [(), ((0.0, 0.0),), ((1.0, 0.0), (0.0, 0.0)), ((2.0, 0.0), (1.0, 0.0))]
    hl.set_goal(0.0, 20.0, 2)
    hl.step(5.0, (3.0, 0.0, 0.0), lomap, mask, 1.5)
    assert seen[-1] == ()


@pytest.mark.parametrize(("sigma", "trail"), [(0.0, 0), (0.5, 0), (0.5, 6)])
def test_numpy_forward_equals_the_torch_network(sigma: float, trail: int):
    """The deployed numpy forward pass gives the torch network's Q-values on random LOMap
    stacks and goals, with the goal plane and without, with a trail plane; the shipped
    model's too."""
    from zenav.planning.ddqn import encode_lomaps

    torch.manual_seed(0)
    s = dataclasses.replace(spec(), goal_sigma=sigma, trail=trail, trail_sigma=0.5)
    # (torch network, its deployed twin: None builds one from the network's weights)
    nets: list[tuple[QNet, NumpyQNet | None]] = [(QNet(s, 64).eval(), None)]
    if sigma and not trail:
        pol = make_subgoal_policy(dataclasses.replace(load_highlevel_config(), policy="ddqn"), PCFG)
        assert isinstance(pol, DDQNPolicy) and pol.spec.goal_plane and pol.fast is not None
        hidden = load_highlevel_config().hidden
        nets.append((load_qnet(pol.path, pol.spec, hidden), pol.fast))
    rng = np.random.default_rng(0)
    for net, deployed in nets:
        fast = deployed or NumpyQNet(net.spec, 64, state_arrays(net), Path("x"))
        for _ in range(5):
            maps = rng.integers(0, 3, (net.spec.history, net.spec.lomap_size, net.spec.lomap_size))
            maps = maps.astype(np.uint8)
            th = rng.uniform(-math.pi, math.pi)
            g = np.array([rng.uniform(0, 1), math.cos(th), math.sin(th)], np.float32)
            tr = None
            if net.spec.trail:  # some points on the map, the rest padding
                visited = rng.uniform(-5, 5, (rng.integers(0, net.spec.trail + 1), 2))
                tr = trail_points((0.3, -0.2, 0.7), visited, net.spec.trail)
            with torch.no_grad():
                want = net(
                    torch.from_numpy(encode_lomaps(maps)[None]),
                    torch.from_numpy(g[None]),
                    None if tr is None else torch.from_numpy(tr[None]),
                )[0].numpy()
            got = fast(maps, g, tr)
            assert got.shape == want.shape
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-4 * max(1.0, np.abs(want).max()))


# -- the shipped model -------------------------------------------------------------------------


def test_shipped_policy_picks_allowed_sectors():
    pol = make_subgoal_policy(dataclasses.replace(load_highlevel_config(), policy="ddqn"), PCFG)
    assert isinstance(pol, DDQNPolicy)
    env = HighLevelEnv(ENV_CFG)
    for s in range(3):
        obs, _ = env.reset(seed=s)
        d, _, k = pol.choose(
            HighLevelObs(
                obs["lomaps"], obs["mask"].astype(bool), env.goal_polar(env.world.pose, env.goal)
            )
        )  # type: ignore[arg-type]
        assert obs["mask"][k] and 0 < d <= PCFG.range_max


def test_validate_runs_models_beside_the_oracle_on_the_same_episodes():
    """``zenav train validate``: each model built from its own metadata, the oracle, the
    local planner and random sectors on the same fresh held-out episodes; the oracle is never
    worse than random, and the detour shares are shares of the successes."""
    from zenav.train.highlevel import validate

    res = validate(["models/highlevel_ddqn.safetensors"], 4, 50000, ENV_CFG, (2.0,))
    assert set(res) == {"models/highlevel_ddqn.safetensors", "oracle", "local", "random"}
    assert all(0 <= r["SR"] <= 100 and r["subgoals"] >= 1 for r in res.values())
    assert res["oracle"]["SR"] >= res["random"]["SR"]
    oracle = res["oracle"]
    assert oracle["SR"] > 0 and oracle["way_median"] > 0 and 0 <= oracle["over_2x"] <= 100


def test_the_validate_config_names_shipped_models_and_refuses_a_ratio_below_one(tmp_path):
    from zenav.train.highlevel import load_validate_config

    cfg = load_validate_config()
    assert cfg.models and all(Path(m).is_file() for m in cfg.models)
    bad = tmp_path / "validate.yaml"
    bad.write_text(
        "base: " + str(Path("config/train/validate.yaml").resolve()) + "\ndetour_ratios: [0.5]\n"
    )
    with pytest.raises(ConfigError, match="detour_ratios"):
        load_validate_config(bad)


def test_an_episodes_way_is_its_straight_moves_from_the_start():
    """The way that validate compares with the shortest is the length of the moves between
    decision points: at least the straight distance from the start to where it ended, and
    the shortest way is the A* distance at the start."""
    env = HighLevelEnv(ENV_CFG, evaluation=True)
    poses: list[np.ndarray] = []

    def choose(obs: dict[str, np.ndarray]) -> int:
        assert env.world is not None
        poses.append(env.world.pose[:2].copy())
        return oracle_chooser(env)(obs)

    ep = hl_episode(env, choose, 50001)
    assert env.world is not None and env.field is not None
    poses.append(env.world.pose[:2].copy())
    legs = float(sum(np.hypot(*(b - a)) for a, b in zip(poses, poses[1:], strict=False)))
    assert ep.way == pytest.approx(legs)
    assert ep.way >= float(np.hypot(*(poses[-1] - poses[0])))
    assert ep.shortest == pytest.approx(env.field.value(*poses[0]))
    assert ep.subgoals == len(poses) - 1


def test_hierarchy_escapes_the_home2_trap():
    """The headline: DDQN sub-goals + the CPO controller reach a goal inside the U-shaped
    bedroom whose door faces away (the low level alone drives into the back wall)."""
    sc = load_scenario("home2")
    world = make_world("fast", sc)
    oracle = Oracle(load_oracle_config())
    ep = run_episode(world, make_stack("ddqn", "cpo"), oracle, load_eval_config(), 0, 5, task=0)
    assert ep.success, ep


def test_policy_mover_drives_toward_the_subgoal_with_the_named_weights():
    """mover: policy hands each sub-goal to the trained low level; lowlevel_model swaps its
    weights without touching config/lowlevel.yaml."""
    cfg = dataclasses.replace(load_hl_env_config(), mover="policy", maps=4)
    env = HighLevelEnv(cfg)
    obs, _ = env.reset(seed=3)
    assert env.world is not None
    start = env.world.pose.copy()
    allowed = np.flatnonzero(obs["mask"])  # the farthest allowed sector's point
    far = [float(np.hypot(*(env.subgoal_point(int(s), start) - start[:2]))) for s in allowed]
    a = int(allowed[int(np.argmax(far))])
    target = env.subgoal_point(a, start)
    env.step(a)
    before = float(np.hypot(*(target - start[:2])))
    after = float(np.hypot(*(target - env.world.pose[:2])))
    assert before > 2.0 and after < before - 1.0, (before, after)
    assert env._low_policy().path == project_path("models/lowlevel_cpo.safetensors")
    other = HighLevelEnv(
        dataclasses.replace(cfg, lowlevel_model="models/lowlevel_cpo_costhorizon.safetensors")
    )
    assert other._low_policy().path == project_path("models/lowlevel_cpo_costhorizon.safetensors")


@pytest.mark.parametrize(
    "path",
    sorted(str(p) for p in Path("config/train").glob("highlevel*.yaml") if "_env" not in p.name),
)
def test_every_high_level_training_config_loads_with_its_env(path: str):
    """The tried recipes stay runnable: each loads and validates, names an env config that
    loads too, and an init model that exists."""
    cfg = load_dqn_config(path)
    env = load_hl_env_config(cfg.env)  # loading validates
    assert not cfg.init or project_path(cfg.init).exists(), cfg.init
    if env.lowlevel_model:
        assert project_path(env.lowlevel_model).exists(), env.lowlevel_model


def test_congestion_rule_decides_where_the_deployed_planner_would():
    """update_rule: congestion ends a straight move once the robot is within the update
    distance of the sub-goal, as the planner's rule does (zenav/planning/highlevel.py), one
    test step after the previous point where it was not; reach drives on to the sub-goal."""
    ends = {}
    for rule in ("reach", "congestion"):
        env = HighLevelEnv(dataclasses.replace(load_hl_env_config(), update_rule=rule))
        obs, _ = env.reset(seed=3)
        assert env.world is not None
        start = env.world.pose.copy()
        allowed = np.flatnonzero(obs["mask"])
        far = [float(np.hypot(*(env.subgoal_point(int(s), start) - start[:2]))) for s in allowed]
        a = int(allowed[int(np.argmax(far))])
        target = env.subgoal_point(a, start)
        _, _, _, _, info = env.step(a)
        ends[rule] = float(np.hypot(*(target - env.world.pose[:2])))
        if rule == "congestion":
            du = env._update_distance()
            assert not info["bad"]
            assert ends[rule] < du, (ends[rule], du)
            # a test step earlier the sub-goal was not yet within the update distance there
            heading = env.world.pose[2]
            step = env.cfg.update_check
            env.world.pose[:2] -= step * np.array([math.cos(heading), math.sin(heading)])
            assert ends[rule] + step >= env._update_distance() - 1e-2
    assert ends["reach"] < 1e-6 < ends["congestion"], ends


def test_expert_labels_put_the_margin_on_the_agents_own_states():
    """DAgger-style labels: an agent episode recorded with the oracle's sector at each state
    is an expert sample for that sector (not for the action taken) with its own goal, never
    when relabelled; without labels agent samples carry no margin; margin updates on random
    acting with labels make the greedy choice follow the labels."""
    env = HighLevelEnv(ENV_CFG)
    rng = np.random.default_rng(1)
    eps = []
    for seed in range(6):
        obs, _ = env.reset(seed=seed)
        rec = Recorder(env, obs, demo=False)
        for _ in range(6):
            a = int(rng.choice(np.flatnonzero(obs["mask"])))
            label = env.oracle_action()
            obs, r, term, trunc, info = env.step(a)
            rec.add(a, obs, r, term, info, label)
            if term or trunc:
                break
        eps.append(rec.finish(rng, 2))
    items = [(ep, t) for ep in eps for t in range(ep.length)]
    labels = torch.tensor([int(ep.expert[t]) for ep, t in items])
    b = make_batch(items, ENV_CFG, 0.0, np.random.default_rng(0), load_dqn_config().gamma)
    assert bool(b.expert.all()) and torch.equal(b.expert_action, labels)
    assert bool((b.action != labels).any()), "random acting should differ from the oracle"
    her = make_batch(items, ENV_CFG, 1.0, np.random.default_rng(0), load_dqn_config().gamma)
    relabelled = her.goal[:, 0] != b.goal[:, 0]
    assert bool(relabelled.any()) and not bool(her.expert[relabelled].any())
    unlabelled = [dataclasses.replace(ep, expert=np.zeros(0, np.int64)) for ep in eps]
    nb = make_batch(
        [(ep, t) for ep in unlabelled for t in range(ep.length)],
        ENV_CFG,
        0.0,
        np.random.default_rng(0),
        load_dqn_config().gamma,
    )
    assert not bool(nb.expert.any())
    with pytest.raises(ValueError, match="expert labels"):
        obs, _ = env.reset(seed=0)
        rec = Recorder(env, obs, demo=False)
        for label in (env.oracle_action(), None):
            a = int(np.flatnonzero(obs["mask"])[0])
            obs, r, term, trunc, info = env.step(a)
            rec.add(a, obs, r, term, info, label)
        rec.finish(rng, 0)
    learner = Learner(dataclasses.replace(load_dqn_config(), threads=1), ENV_CFG, spec())

    def agreement() -> float:
        with torch.no_grad():
            q = masked(learner.q(b.maps, b.goal), b.mask)
        return float((q.argmax(1) == labels).float().mean())

    before = agreement()
    for _ in range(300):
        learner.update(b)
    assert before < 0.3 and agreement() >= 0.9, f"{before:.0%} -> {agreement():.0%}"


def test_tiny_run_with_expert_labels_trains_the_margin_without_demonstrations(tmp_path: Path):
    """With expert_labels and no demonstrations the only margin samples are the agent's own
    labelled states: the logged margin loss is non-zero once updates start."""
    cfg = tiny_dqn_cfg(tmp_path, demo_episodes=0, pretrain_updates=0, expert_labels=True)
    train(cfg, ENV_CFG, progress=False, references=False)
    rows = (tmp_path / "run" / "log.csv").read_text().splitlines()
    head = rows[0].split(",")
    margins = [
        float(r.split(",")[head.index("margin")])
        for r in rows[1:]
        if r.split(",")[head.index("margin")]
    ]
    assert margins and max(margins) > 0


def test_the_local_planner_demonstrates_when_it_is_the_expert(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
):
    """expert: local: every demonstration's action is the local planner's sector at its state
    (a function of the observation, not of the map); the map's oracle is never asked."""
    from zenav.train.highlevel import Trainer

    cfg = tiny_dqn_cfg(tmp_path, expert="local", demo_episodes=3)
    tr = Trainer(cfg, ENV_CFG)
    given: list[int] = []
    real = tr.env.local_action

    def spy() -> int:
        given.append(real())
        return given[-1]

    monkeypatch.setattr(tr.env, "local_action", spy)
    monkeypatch.setattr(tr.env, "oracle_action", lambda: pytest.fail("the oracle was asked"))
    tr.collect_demos(progress=False)
    acts = [int(a) for ep in tr.demos.episodes for a in ep.actions]
    assert acts and acts == [max(a, 0) for a in given]
    with pytest.raises(ValueError, match="expert"):
        dataclasses.replace(cfg, expert="nobody").validate()


def test_sector_oracle_reaches_the_home2_bedroom_in_the_deployed_loop():
    """The mask's upper bound (the allowed sector nearest the goal by A* distance, what the
    sub-goal env is checked with) drives the deployed loop into the bedroom on a near-shortest
    path: the sectors and the mask leave the way in open; a learned policy that circles the
    room is the policy's fault. Graph evaluation refuses it (the service has no map)."""
    from zenav.errors import ConfigError
    from zenav.eval.runner import PRESETS, EvalSpec, evaluate

    sc = load_scenario("home2")
    world = make_world("fast", sc)
    oracle = Oracle(load_oracle_config())
    hl, ll = PRESETS["oracle-sectors-cpo"]
    ep = run_episode(world, make_stack(hl, ll), oracle, load_eval_config(), 0, 5, task=0)
    assert ep.success and ep.path_length < 1.5 * ep.shortest_length, ep
    with pytest.raises(ConfigError, match="one process"):
        evaluate(EvalSpec("home2", hl, ll, 1, seed=5, graph=True), progress=False)
