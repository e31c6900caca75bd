"""High-level policy training: dueling double DQN with hindsight relabelling, action masks and
(a documented addition to the paper) demonstrations with a DQfD-style margin loss.

``zenav train highlevel`` runs :func:`train`:

1. Demonstrations: ``demo_episodes`` episodes on training maps driven by the A* oracle (the
   allowed sector of greatest A* progress). They fill a separate replay buffer, and a
   ``pretrain_updates`` phase fits Q to them with the TD loss plus a large-margin loss
   (Hester et al., 2018: ``max_a [Q(s, a) + margin (a != a_E)] - Q(s, a_E)`` over allowed
   sectors), so Q ranks the expert's sector first. The DESIGN notes why raw oracle actions
   in the agent's buffer did worse; the margin loss touches only demonstration samples,
   unless ``expert_labels`` is on: then every state the agent visits is also labelled with
   the oracle's sector (DAgger, Ross et al., 2011: the agent still acts, so its failures stay
   in its buffer; only the label is the expert's), and the margin loss applies to those
   states with that label, so the expert is imitated where the learner goes, not only where
   the expert went.
2. Agent episodes with masked epsilon-greedy exploration; after every env step,
   ``updates_per_step`` gradient steps on batches drawn from both buffers
   (``demo_fraction`` of each batch from demonstrations).
3. Targets: double DQN, ``r + gamma * Q_target(s', argmax_{a' allowed in s'} Q(s', a'))``,
   the next state's mask stored with the transition.
4. Hindsight: with probability ``her_p`` a sampled transition is relabelled with a goal the
   same episode reached later (``her_goals`` future positions per episode). Its reward and
   done flag are recomputed for that goal: the A* distances come from a distance field per
   relabelled goal (one Dijkstra per goal on the reward grid), "reached" from the same
   last-leg rule on the stored LOMap, and the goal's polar inputs from the stored poses.
   A trail (the env's ``trail``) is rebuilt from the stored poses too: it does not depend on
   the goal, so a relabelled transition keeps it.

Periodic greedy evaluation on held-out maps; checkpoints; ``--resume``; the best evaluated
network goes to the config's ``model`` with metadata, log and curve. The shipped model takes
two runs: ``config/train/highlevel_trail.yaml`` from scratch (``models/highlevel_ddqn_trail.safetensors``),
then ``config/train/highlevel_trail_nstep.yaml`` on from it with 3-step targets
(``init``, ``n_step``; ``models/highlevel_ddqn_nstep.safetensors``), resumed to 26 000 decisions
(``--resume --steps 26000``; ``models/highlevel_ddqn_nstep_long.safetensors``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import torch

from zenav.config import load, project_path, to_dict
from zenav.planning.ddqn import HighLevelSpec, encode_lomaps
from zenav.planning.highlevel import goal_features, trail_points
from zenav.planning.qnet import QNet, masked
from zenav.policy.modelfile import check_model_path
from zenav.policy.nets import save_model
from zenav.train.common import (
    TrainLog,
    add_init,
    init_record,
    load_checkpoint,
    log_columns,
    resume_hash,
    save_checkpoint,
    stamp,
)
from zenav.train.highlevel_env import HighLevelEnv, HighLevelEnvConfig, load_hl_env_config


@dataclass(frozen=True)
class DQNConfig:
    """env: env config file. seed. total_steps: agent decisions. hidden: width of the hidden
    layer; channels: conv widths; goal_sigma [m]: width of the goal drawn as a map plane (0:
    none, the paper's input; see zenav.planning.ddqn); trail_sigma [m]: width of the points
    of the trail plane (with the env's ``trail`` > 0). lr, gamma, batch, buffer (transitions), target_every
    (updates), updates_per_step, learning_starts (agent steps), eps_start/eps_end/eps_decay
    (steps). her_p, her_goals. demo_episodes, demo_fraction, pretrain_updates, margin,
    margin_weight. grad_clip. eval_every (steps), eval_episodes, eval_seed. checkpoint_every
    (steps). threads. tensorboard: also log to TensorBoard event files in ``run_dir/tb``.
    run_dir, model. n_step: TD targets over this many decisions (the rewards summed with
    their discounts, then the bootstrap; 1: the one-step target). init: a sub-goal model whose
    weights start the training (fine-tuning; "" = from scratch); its metadata is carried into
    the new model's. expert_labels: label the agent's own states with the expert's sector
    and apply the margin loss to them too (DAgger-style; an addition, docs/learning.md).
    expert: who demonstrates and labels: "oracle" (the map's A* choice among the allowed
    sectors) or "local" (the mapless local planner, :mod:`zenav.planning.local`, whose choice
    is a function of the policy's own input)."""

    env: str = "config/train/highlevel_env.yaml"
    seed: int = 0
    total_steps: int = 30000
    hidden: int = 256
    channels: list[int] = field(default_factory=lambda: [16, 32, 32])
    goal_sigma: float = 0.0
    trail_sigma: float = 0.0
    lr: float = 3e-4
    gamma: float = 0.95
    batch: int = 64
    buffer: int = 100000
    target_every: int = 500
    updates_per_step: int = 1
    learning_starts: int = 500
    eps_start: float = 0.3
    eps_end: float = 0.02
    eps_decay: int = 15000
    her_p: float = 0.5
    her_goals: int = 4
    demo_episodes: int = 600
    demo_fraction: float = 0.25
    pretrain_updates: int = 3000
    margin: float = 0.8
    margin_weight: float = 1.0
    grad_clip: float = 10.0
    eval_every: int = 2000
    eval_episodes: int = 100
    eval_seed: int = 777
    checkpoint_every: int = 2000
    threads: int = 2
    tensorboard: bool = True
    run_dir: str = "runs/highlevel_ddqn"
    model: str = "models/highlevel_ddqn.safetensors"
    n_step: int = 1
    init: str = ""
    expert_labels: bool = False
    expert: str = "oracle"

    def validate(self) -> None:
        if self.expert not in ("oracle", "local"):
            raise ValueError(f"expert must be oracle or local, not {self.expert!r}")
        if len(self.channels) != 3 or self.batch < 1 or self.total_steps < 0:
            raise ValueError("channels needs three widths; batch >= 1; total_steps >= 0")
        if self.n_step < 1:
            raise ValueError("n_step >= 1")
        if not 0 <= self.her_p <= 1 or not 0 <= self.demo_fraction < 1:
            raise ValueError("her_p in [0, 1], demo_fraction in [0, 1)")
        check_model_path(Path(self.model))


def load_dqn_config(path: str | Path = "config/train/highlevel.yaml") -> DQNConfig:
    return load(DQNConfig, project_path(path))


@dataclass
class ValidateConfig:
    """``zenav train validate``: sub-goal models beside the references on fresh episodes."""

    models: list[str] = field(default_factory=list)  # the shipped model and those before it
    episodes: int = 400
    seed: int = 50000  # the first episode's seed, apart from the trainer's evaluation seeds
    # the shares of successes whose way is longer than these multiples of the shortest
    detour_ratios: list[float] = field(default_factory=list)

    def validate(self) -> None:
        if self.episodes < 1 or any(k <= 1.0 for k in self.detour_ratios):
            raise ValueError("episodes >= 1; detour_ratios above 1")


def load_validate_config(path: str | Path = "config/train/validate.yaml") -> ValidateConfig:
    return load(ValidateConfig, project_path(path))  # validated as it loads


# -- replay ----------------------------------------------------------------------------------


@dataclass
class Episode:
    """One episode's states 0..T (T decisions) and what HER needs to relabel it."""

    lomaps: np.ndarray  # uint8[T+1, H, W]
    scans: np.ndarray  # float32[T+1, beams] (raw-lidar ablation only, else empty)
    masks: np.ndarray  # bool[T+1, S]
    poses: np.ndarray  # float64[T+1, 3]
    actions: np.ndarray  # int64[T]
    rewards: np.ndarray  # float64[T] for the episode's own goal
    dones: np.ndarray  # bool[T]
    bad: np.ndarray  # bool[T]
    goal: np.ndarray  # float64[2]
    demo: bool
    # the A* oracle's sector at each state 0..T-1 (-1: none allowed); empty: no labels (a
    # demonstration's own actions are its labels)
    expert: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    her_index: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))  # state k
    her_dist: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))  # [G, T+1]
    her_reached: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), bool))  # [G, T+1]

    @property
    def length(self) -> int:
        return len(self.actions)

    def stack(self, t: int, history: int, lidar: bool = False) -> np.ndarray:
        """[history, ...]: LOMaps (or scans) of states t, t-1, ... (the oldest repeats at the
        start), as :class:`~zenav.perception.core.LoMapHistory` stacks them."""
        idx = [max(0, t - i) for i in range(history)]
        return (self.scans if lidar else self.lomaps)[idx]


class Recorder:
    """Collects one episode from env steps and finishes it with the hindsight tables."""

    def __init__(self, env: HighLevelEnv, obs: dict[str, np.ndarray], demo: bool) -> None:
        self.env = env
        self.demo = demo
        assert env.world is not None
        self.lomaps = [obs["lomaps"][0].copy()]
        self.scans = [obs["scans"][0].copy()] if "scans" in obs else []
        self.masks = [obs["mask"].astype(bool)]
        self.poses = [env.world.pose.copy()]
        self.actions: list[int] = []
        self.rewards: list[float] = []
        self.dones: list[bool] = []
        self.bad: list[bool] = []
        self.expert: list[int] = []

    def add(
        self,
        action: int,
        obs: dict[str, np.ndarray],
        r: float,
        done: bool,
        info: dict,
        expert: int | None = None,
    ) -> None:
        """One decision; ``expert``: the oracle's sector at the state it was made in (DAgger
        labels; give it for every decision of an episode or for none)."""
        self.actions.append(int(action))
        if expert is not None:
            self.expert.append(int(expert))
        self.rewards.append(r)
        self.dones.append(done)
        self.bad.append(bool(info["bad"]))
        self.lomaps.append(obs["lomaps"][0].copy())
        if "scans" in obs:
            self.scans.append(obs["scans"][0].copy())
        self.masks.append(obs["mask"].astype(bool))
        self.poses.append(info["pose"].copy())

    def finish(self, rng: np.random.Generator, her_goals: int) -> Episode:
        env = self.env
        ep = Episode(
            lomaps=np.array(self.lomaps),
            scans=np.array(self.scans, np.float32),
            masks=np.array(self.masks),
            poses=np.array(self.poses),
            actions=np.array(self.actions, np.int64),
            rewards=np.array(self.rewards),
            dones=np.array(self.dones, bool),
            bad=np.array(self.bad, bool),
            goal=env.goal.copy(),
            demo=self.demo,
            expert=np.array(self.expert, np.int64),
        )
        if len(ep.expert) not in (0, ep.length):
            raise ValueError("expert labels for some decisions of an episode but not all")
        T = ep.length
        if T >= 1 and her_goals > 0:
            ks = np.unique(rng.integers(1, T + 1, size=her_goals))
            grid = env.map(env.map_index).grid
            dist = np.zeros((len(ks), T + 1))
            reached = np.zeros((len(ks), T + 1), bool)
            for g, k in enumerate(ks):
                goal = ep.poses[k, :2]
                f = grid.distance_field(float(goal[0]), float(goal[1]))
                for t in range(T + 1):
                    dist[g, t] = env.distance(f, ep.poses[t], goal)
                    reached[g, t] = env.reached(ep.poses[t], goal, ep.lomaps[t])
            ep.her_index, ep.her_dist, ep.her_reached = ks, dist, reached
        return ep


class Replay:
    """Episodes, sampled by transition; the oldest episodes drop out past ``capacity``."""

    def __init__(self, capacity: int) -> None:
        self.capacity = capacity
        self.episodes: list[Episode] = []
        self.size = 0

    def add(self, ep: Episode) -> None:
        if ep.length == 0:
            return
        self.episodes.append(ep)
        self.size += ep.length
        while self.size > self.capacity and len(self.episodes) > 1:
            self.size -= self.episodes.pop(0).length

    def sample(self, n: int, rng: np.random.Generator) -> list[tuple[Episode, int]]:
        lengths = np.array([e.length for e in self.episodes], np.float64)
        eps = rng.choice(len(self.episodes), size=n, p=lengths / lengths.sum())
        return [(self.episodes[i], int(rng.integers(self.episodes[i].length))) for i in eps]


@dataclass
class TorchBatch:
    maps: torch.Tensor
    goal: torch.Tensor
    action: torch.Tensor
    reward: torch.Tensor
    done: torch.Tensor
    next_maps: torch.Tensor
    next_goal: torch.Tensor
    next_mask: torch.Tensor
    mask: torch.Tensor
    expert: torch.Tensor  # bool: a sample with its own goal and an expert's sector
    # int64: that sector (a demonstration's own action, or the oracle's label of an agent state)
    expert_action: torch.Tensor
    # the bootstrap's weight: gamma ** (decisions to the next state), 0 when done
    discount: torch.Tensor
    trail: torch.Tensor | None = None  # float[B, k, 2] with a trail, else None
    next_trail: torch.Tensor | None = None


def transition_reward(
    ep: Episode, g: int | None, t: int, env_cfg: HighLevelEnvConfig
) -> tuple[float, bool]:
    """Reward and done of decision ``t`` for the episode's own goal (``g`` None) or for its
    hindsight goal ``g``, recomputed as the env would have given them for that goal."""
    if g is None:
        return float(ep.rewards[t]), bool(ep.dones[t])
    done = bool(ep.her_reached[g, t + 1])
    d0, d1 = ep.her_dist[g, t], ep.her_dist[g, t + 1]
    r = env_cfg.step_reward + (env_cfg.bad_reward if ep.bad[t] else 0.0)
    r += env_cfg.arrival_reward if done else 0.0
    if math.isfinite(d0) and math.isfinite(d1):
        r += env_cfg.progress_weight * (d0 - d1)
    r -= env_cfg.path_cost * float(np.hypot(*(ep.poses[t + 1, :2] - ep.poses[t, :2])))
    return r, done


def make_batch(
    items: list[tuple[Episode, int]],
    env_cfg: HighLevelEnvConfig,
    her_p: float,
    rng: np.random.Generator,
    gamma: float,
    n_step: int = 1,
) -> TorchBatch:
    """Transitions (relabelled with probability ``her_p``) as tensors: each item spans up to
    ``n_step`` decisions (fewer where the goal is reached or the episode ends) and carries its
    reward sum, discounted by ``gamma``, and the bootstrap's ``discount``."""
    h, scale = env_cfg.history, env_cfg.goal_scale
    lidar = env_cfg.input == "lidar"

    def encode(stacks: np.ndarray) -> np.ndarray:
        return stacks.astype(np.float32) if lidar else encode_lomaps(stacks)

    maps: list[np.ndarray] = []
    nmaps: list[np.ndarray] = []
    goals: list[np.ndarray] = []
    ngoals: list[np.ndarray] = []
    masks: list[np.ndarray] = []
    nmasks: list[np.ndarray] = []
    acts: list[int] = []
    rews: list[float] = []
    dones: list[bool] = []
    expert: list[bool] = []
    expert_acts: list[int] = []
    k = env_cfg.trail
    trails: list[np.ndarray] = []
    ntrails: list[np.ndarray] = []
    discounts: list[float] = []
    for ep, t in items:
        goal, own, g = ep.goal, True, None
        future = np.flatnonzero(ep.her_index > t)
        if len(future) and rng.uniform() < her_p:
            g = int(rng.choice(future))
            goal = ep.poses[ep.her_index[g], :2]
            own = False
        r, done = transition_reward(ep, g, t, env_cfg)
        nxt, w = t + 1, gamma
        while not done and nxt - t < n_step and nxt < ep.length:
            ri, done = transition_reward(ep, g, nxt, env_cfg)
            r += w * ri
            w *= gamma
            nxt += 1
        discounts.append(0.0 if done else w)
        for pose, store in ((ep.poses[t], goals), (ep.poses[nxt], ngoals)):
            dx, dy = goal[0] - pose[0], goal[1] - pose[1]
            th = math.atan2(dy, dx) - pose[2]
            store.append(goal_features(math.hypot(dx, dy), th, scale))
        maps.append(ep.stack(t, h, lidar))
        nmaps.append(ep.stack(nxt, h, lidar))
        acts.append(int(ep.actions[t]))
        rews.append(r)
        dones.append(done)
        masks.append(ep.masks[t])
        nmasks.append(ep.masks[nxt])
        label = int(ep.actions[t]) if ep.demo else (int(ep.expert[t]) if len(ep.expert) else -1)
        expert.append(own and label >= 0 and bool(ep.masks[t][label]))
        expert_acts.append(max(label, 0))
        if k:  # the positions at the earlier decisions, newest first, as the env gives them
            trails.append(trail_points(ep.poses[t], ep.poses[:t][::-1, :2], k))
            ntrails.append(trail_points(ep.poses[nxt], ep.poses[:nxt][::-1, :2], k))
    return TorchBatch(
        maps=torch.from_numpy(encode(np.array(maps))),
        goal=torch.from_numpy(np.array(goals)),
        action=torch.tensor(acts),
        reward=torch.tensor(rews, dtype=torch.float32),
        done=torch.tensor(dones, dtype=torch.float32),
        next_maps=torch.from_numpy(encode(np.array(nmaps))),
        next_goal=torch.from_numpy(np.array(ngoals)),
        next_mask=torch.from_numpy(np.array(nmasks)),
        mask=torch.from_numpy(np.array(masks)),
        expert=torch.tensor(expert),
        expert_action=torch.tensor(expert_acts),
        discount=torch.tensor(discounts, dtype=torch.float32),
        trail=torch.from_numpy(np.array(trails)) if k else None,
        next_trail=torch.from_numpy(np.array(ntrails)) if k else None,
    )


# -- the learner -----------------------------------------------------------------------------


class Learner:
    def __init__(self, cfg: DQNConfig, env_cfg: HighLevelEnvConfig, spec: HighLevelSpec) -> None:
        self.cfg = cfg
        self.env_cfg = env_cfg
        self.spec = spec
        self.q = QNet(spec, cfg.hidden)
        self.target = QNet(spec, cfg.hidden)
        self.target.load_state_dict(self.q.state_dict())
        self.opt = torch.optim.Adam(self.q.parameters(), lr=cfg.lr)
        self.updates = 0

    def losses(self, b: TorchBatch) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(total, TD, margin) losses of a batch."""
        cfg = self.cfg
        q = self.q(b.maps, b.goal, b.trail)
        qa = q.gather(1, b.action[:, None])[:, 0]
        with torch.no_grad():  # s′'s input planes drawn once for both networks
            xn = self.q.inputs(b.next_maps, b.next_goal, b.next_trail)
            qn = self.q.head(xn, b.next_goal)
            a2 = masked(qn, b.next_mask).argmax(1, keepdim=True)
            q2 = self.target.head(xn, b.next_goal).gather(1, a2)[:, 0]
            y = b.reward + b.discount * q2
        td = torch.nn.functional.smooth_l1_loss(qa, y)
        margin = torch.zeros((), dtype=q.dtype)
        if bool(b.expert.any()):
            qe = q[b.expert]
            ae = b.expert_action[b.expert][:, None]
            m = torch.full_like(qe, cfg.margin)
            m.scatter_(1, ae, 0.0)
            best = masked(qe + m, b.mask[b.expert]).max(1).values
            margin = (best - qe.gather(1, ae)[:, 0]).mean()
        return td + cfg.margin_weight * margin, td, margin

    def update(self, b: TorchBatch) -> dict[str, float]:
        loss, td, margin = self.losses(b)
        self.opt.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.q.parameters(), self.cfg.grad_clip)
        self.opt.step()
        self.updates += 1
        if self.updates % self.cfg.target_every == 0:
            self.target.load_state_dict(self.q.state_dict())
        return {"loss": loss.item(), "td": td.item(), "margin": margin.item()}

    @torch.no_grad()
    def act(self, obs: dict[str, np.ndarray]) -> int:
        lidar = self.env_cfg.input == "lidar"
        maps = torch.from_numpy(
            (obs["scans"] if lidar else encode_lomaps(obs["lomaps"]))[None].astype(np.float32)
        )
        g = torch.from_numpy(obs["goal"][None])
        t = torch.from_numpy(obs["trail"][None]) if "trail" in obs else None
        q = self.q(maps, g, t)
        return int(masked(q, torch.from_numpy(obs["mask"].astype(bool))[None]).argmax(1)[0])


def explore(
    learner: Learner, obs: dict[str, np.ndarray], eps: float, rng: np.random.Generator
) -> int:
    """Masked epsilon-greedy: a random allowed sector with probability eps, else the greedy one."""
    allowed = np.flatnonzero(obs["mask"])
    if len(allowed) and rng.uniform() < eps:
        return int(rng.choice(allowed))
    return learner.act(obs)


class HLEpisode(NamedTuple):
    """One high-level episode: its outcome, and the way the robot drove (the sum of the
    straight displacements between decision points, to where the low level takes over) over
    the A* distance from its start (the way's ratio to the shortest one)."""

    success: bool
    subgoals: int
    ret: float
    way: float
    shortest: float


def run_episode(env: HighLevelEnv, choose: Any, seed: int) -> HLEpisode:
    """One episode with ``choose(obs) -> sector``."""
    obs, _ = env.reset(seed=seed)
    assert env.world is not None and env.field is not None
    shortest = float(env.field.value(*env.world.pose[:2]))
    ret, n, way = 0.0, 0, 0.0
    while True:
        before = env.world.pose[:2].copy()
        obs, r, term, trunc, _ = env.step(choose(obs))
        way += float(np.hypot(*(env.world.pose[:2] - before)))
        ret += r
        n += 1
        if term or trunc:
            return HLEpisode(term, n, ret, way, shortest)


def evaluate_policies(
    env_cfg: HighLevelEnvConfig,
    choosers: dict[str, Any],
    episodes: int,
    seed: int,
    detours: tuple[float, ...] = (),
) -> dict[str, dict[str, float]]:
    """SR, sub-goals per episode and return of each policy on the same held-out episodes,
    and over its successes the way driven over the shortest (median, mean, and the share
    of successes ``over_{k}x`` beyond each of ``detours`` times it)."""
    out: dict[str, dict[str, float]] = {}
    for name, make in choosers.items():
        env = HighLevelEnv(env_cfg, evaluation=True)
        choose = make(env)
        res = [run_episode(env, choose, seed + i) for i in range(episodes)]
        ok = [r for r in res if r.success]
        ratio = np.array([r.way / r.shortest for r in ok if r.shortest > 0.0])
        stats = {
            "SR": 100.0 * len(ok) / len(res),
            "subgoals": float(np.mean([r.subgoals for r in res])),
            "subgoals_success": float(np.mean([r.subgoals for r in ok])) if ok else math.nan,
            "return": float(np.mean([r.ret for r in res])),
            "way_median": float(np.median(ratio)) if len(ratio) else math.nan,
            "way_mean": float(ratio.mean()) if len(ratio) else math.nan,
        }
        for k in detours:
            stats[f"over_{k:g}x"] = float(100.0 * (ratio > k).mean()) if len(ratio) else math.nan
        out[name] = stats
    return out


def expert_action(env: HighLevelEnv, expert: str) -> int:
    """The sector of ``expert`` (``DQNConfig.expert``) in the env's state; -1 for none."""
    return env.local_action() if expert == "local" else env.oracle_action()


def expert_chooser(expert: str) -> Any:
    """A chooser for :func:`evaluate_policies` acting as ``expert`` (:func:`expert_action`;
    sector 0 where it has none)."""

    def make(env: HighLevelEnv) -> Any:
        def choose(obs: dict[str, np.ndarray]) -> int:
            a = expert_action(env, expert)
            return a if a >= 0 else 0

        return choose

    return make


oracle_chooser = expert_chooser("oracle")
local_chooser = expert_chooser("local")


def model_chooser(path: str | Path, threads: int = 1) -> Any:
    """A chooser for :func:`evaluate_policies` from a sub-goal model file, built with the
    observation layout and width its own metadata records."""
    from zenav.planning.ddqn import DDQNPolicy
    from zenav.planning.highlevel import HighLevelObs
    from zenav.policy.modelfile import read_model

    path = project_path(path)
    _, meta = read_model(path)
    spec = HighLevelSpec(**meta["spec"])

    def make(env: HighLevelEnv) -> Any:
        pol = DDQNPolicy(path, env.pcfg, spec, meta["net"]["hidden"], threads)

        def choose(obs: dict[str, np.ndarray]) -> int:
            assert env.world is not None
            w = env.world
            goal = env.goal_polar(w.pose, env.goal)
            pose = (float(w.pose[0]), float(w.pose[1]), float(w.pose[2]))
            o = HighLevelObs(
                obs["lomaps"], obs["mask"].astype(bool), goal, pose, tuple(env.visited)
            )
            return pol.choose(o)[2]

        return choose

    return make


def validate(
    models: list[str],
    episodes: int,
    seed: int,
    env_cfg: HighLevelEnvConfig | None = None,
    detours: tuple[float, ...] = (),
) -> dict[str, dict[str, float]]:
    """Sub-goal models side by side with the A* oracle, the mapless local planner and
    random sectors on the same fresh held-out episodes (seeds ``seed`` .. ``seed + episodes
    - 1`` of the evaluation maps): a comparison that the trainer's choice of its best
    evaluation does not flatter."""
    env_cfg = env_cfg or load_hl_env_config()
    choosers: dict[str, Any] = {m: model_chooser(m) for m in models}
    choosers.update(oracle=oracle_chooser, local=local_chooser, random=random_chooser)
    return evaluate_policies(env_cfg, choosers, episodes, seed, detours)


def random_chooser(env: HighLevelEnv) -> Any:
    rng = np.random.default_rng(0)

    def choose(obs: dict[str, np.ndarray]) -> int:
        allowed = np.flatnonzero(obs["mask"])
        return int(rng.choice(allowed)) if len(allowed) else 0

    return choose


FIELDS = [
    "steps",
    "updates",
    "episodes",
    "wall_s",
    "steps_per_s",
    "updates_per_s",
    "eps",
    "success",
    "subgoals",
    "return",
    "loss",
    "td",
    "margin",
    "eval_SR",
    "eval_subgoals",
    "eval_return",
]


class Trainer:
    def __init__(self, cfg: DQNConfig, env_cfg: HighLevelEnvConfig) -> None:
        cfg.validate()
        self.cfg, self.env_cfg = cfg, env_cfg
        torch.set_num_threads(cfg.threads)
        torch.manual_seed(cfg.seed)
        self.env = HighLevelEnv(env_cfg)
        self.spec = HighLevelSpec.make(
            self.env.pcfg,
            env_cfg.history,
            env_cfg.goal_scale,
            cfg.channels,
            env_cfg.input,
            cfg.goal_sigma,
            env_cfg.trail,
            cfg.trail_sigma,
        )
        self.learner = Learner(cfg, env_cfg, self.spec)
        self.init_meta: dict[str, Any] = {}
        if cfg.init:
            from zenav.planning.qnet import load_qnet
            from zenav.policy.modelfile import read_model

            path = project_path(cfg.init)
            start = load_qnet(path, self.spec, cfg.hidden)  # refuses a model of another layout
            self.learner.q.load_state_dict(start.state_dict())
            self.learner.target.load_state_dict(start.state_dict())
            self.init_meta = init_record(cfg.init, read_model(path)[1])
        self.rng = np.random.default_rng(cfg.seed)
        self.agent = Replay(cfg.buffer)
        self.demos = Replay(cfg.buffer)
        self.steps = 0
        self.episodes = 0
        self.wall = 0.0
        self.best: dict[str, float] | None = None
        self.run_dir = project_path(cfg.run_dir)
        self.pretrained = False

    def config_hash(self) -> str:
        return resume_hash(self.cfg, self.env_cfg)

    def eps(self) -> float:
        c = self.cfg
        f = min(1.0, self.steps / max(1, c.eps_decay))
        return c.eps_start + f * (c.eps_end - c.eps_start)

    def collect_demos(self, progress: bool) -> None:
        from tqdm import tqdm

        choose = expert_chooser(self.cfg.expert)(self.env)
        for _ in tqdm(range(self.cfg.demo_episodes), desc="demonstrations", disable=not progress):
            obs, _ = self.env.reset(seed=int(self.rng.integers(2**31)))
            rec = Recorder(self.env, obs, demo=True)
            while True:
                a = choose(obs)
                obs, r, term, trunc, info = self.env.step(a)
                rec.add(a, obs, r, term, info)
                if term or trunc:
                    break
            self.demos.add(rec.finish(self.rng, self.cfg.her_goals))

    def sample(self, n: int) -> TorchBatch:
        cfg = self.cfg
        k_demo = int(round(n * cfg.demo_fraction)) if self.agent.size else n
        items = self.demos.sample(k_demo, self.rng) if k_demo and self.demos.size else []
        if n - len(items) > 0 and self.agent.size:
            items += self.agent.sample(n - len(items), self.rng)
        return make_batch(items, self.env_cfg, cfg.her_p, self.rng, cfg.gamma, cfg.n_step)

    def pretrain(self, progress: bool) -> dict[str, float]:
        from tqdm import tqdm

        stats: dict[str, float] = {}
        for _ in tqdm(range(self.cfg.pretrain_updates), desc="pretraining", disable=not progress):
            stats = self.learner.update(self.sample(self.cfg.batch))
        self.pretrained = True
        return stats

    def evaluate(self) -> dict[str, float]:
        learner = self.learner
        res = evaluate_policies(
            self.env_cfg,
            {"ddqn": lambda env: learner.act},
            self.cfg.eval_episodes,
            self.cfg.eval_seed,
        )["ddqn"]
        return {
            "eval_SR": res["SR"],
            "eval_subgoals": res["subgoals"],
            "eval_return": res["return"],
        }

    def save_checkpoint(self) -> None:
        save_checkpoint(
            {
                "q": self.learner.q.state_dict(),
                "target": self.learner.target.state_dict(),
                "opt": self.learner.opt.state_dict(),
                "updates": self.learner.updates,
                "steps": self.steps,
                "episodes": self.episodes,
                "wall": self.wall,
                "best": self.best,
                "pretrained": self.pretrained,
                "config_hash": self.config_hash(),
            },
            self.run_dir,
        )

    def load_checkpoint(self) -> None:
        st = load_checkpoint(self.run_dir, self.config_hash())
        self.learner.q.load_state_dict(st["q"])
        self.learner.target.load_state_dict(st["target"])
        self.learner.opt.load_state_dict(st["opt"])
        self.learner.updates = st["updates"]
        self.steps, self.episodes, self.wall = st["steps"], st["episodes"], st["wall"]
        self.best, self.pretrained = st["best"], st["pretrained"]
        # replay buffers are not checkpointed (hundreds of MB): they refill, demonstrations
        # are drawn again from a fresh seeded stream
        self.rng = np.random.default_rng([self.cfg.seed, self.steps])


def plot_curve(csv_path: Path, png: Path, refs: dict[str, dict[str, float]] | None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = log_columns(csv_path)
    if cols is None:
        return

    steps = cols["steps"] / 1e3
    fig, ax = plt.subplots(1, 3, figsize=(13, 3.6))
    ax[0].plot(steps, cols["return"], lw=1, label="training (with exploration)")
    ax[0].plot(steps, cols["eval_return"], "o-", ms=3, label="greedy, held-out maps")
    ax[0].set_title("return per episode")
    ax[1].plot(steps, cols["success"] * 100, lw=1, label="training")
    ax[1].plot(steps, cols["eval_SR"], "o-", ms=3, label="greedy, held-out maps")
    ax[2].plot(steps, cols["subgoals"], lw=1, label="training")
    ax[2].plot(steps, cols["eval_subgoals"], "o-", ms=3, label="greedy, held-out maps")
    for name, style in (("oracle", "--"), ("random", ":")):
        if refs and name in refs:
            ax[1].axhline(refs[name]["SR"], color="0.4", ls=style, label=f"{name} sectors")
            ax[2].axhline(refs[name]["subgoals"], color="0.4", ls=style, label=f"{name} sectors")
    ax[1].set_title("success rate [%]")
    ax[2].set_title("sub-goals per episode")
    for a in ax:
        a.set_xlabel("agent decisions [k]")
        a.grid(alpha=0.3)
    ax[1].legend(fontsize=7)
    fig.tight_layout()
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=110)
    plt.close(fig)


def train(
    cfg: DQNConfig,
    env_cfg: HighLevelEnvConfig | None = None,
    resume: bool = False,
    progress: bool = True,
    references: bool = True,
) -> Path:
    """Train and export the best evaluated network; returns the model path."""
    from tqdm import tqdm

    env_cfg = env_cfg or load_hl_env_config(cfg.env)
    tr = Trainer(cfg, env_cfg)
    best_path = tr.run_dir / "best.pt"
    if resume:
        tr.load_checkpoint()
    log = TrainLog(tr.run_dir, FIELDS, tr.steps if resume else None, cfg.tensorboard)
    t_start = time.perf_counter()
    refs: dict[str, dict[str, float]] = {}
    if references:
        refs = evaluate_policies(
            env_cfg,
            {"oracle": oracle_chooser, "random": random_chooser},
            cfg.eval_episodes,
            cfg.eval_seed,
        )
    tr.collect_demos(progress)
    if not tr.pretrained:
        tr.pretrain(progress)
    tr.wall += time.perf_counter() - t_start
    bar = tqdm(
        total=cfg.total_steps,
        initial=min(tr.steps, cfg.total_steps),
        desc="train highlevel ddqn",
        unit="step",
        disable=not progress,
    )
    window: list[tuple[bool, int, float]] = []
    stats: dict[str, float] = {}
    last_eval: dict[str, float] = tr.best or {}
    t_mark, u_mark, s_mark = time.perf_counter(), tr.learner.updates, tr.steps

    def log_row(extra: dict[str, float]) -> None:
        nonlocal t_mark, u_mark, s_mark
        now = time.perf_counter()
        dt = max(now - t_mark, 1e-9)
        row: dict[str, Any] = {
            "steps": tr.steps,
            "updates": tr.learner.updates,
            "episodes": tr.episodes,
            "wall_s": round(tr.wall, 1),
            "steps_per_s": round((tr.steps - s_mark) / dt, 2),
            "updates_per_s": round((tr.learner.updates - u_mark) / dt, 2),
            "eps": round(tr.eps(), 4),
            "success": float(np.mean([w[0] for w in window])) if window else "",
            "subgoals": float(np.mean([w[1] for w in window])) if window else "",
            "return": float(np.mean([w[2] for w in window])) if window else "",
            **stats,
            **extra,
        }
        log.write(row)
        t_mark, u_mark, s_mark = now, tr.learner.updates, tr.steps
        window.clear()

    if tr.best is None:
        ev = tr.evaluate()  # the pretrained network, before any agent experience
        tr.best = ev
        last_eval = ev
        torch.save(tr.learner.q.state_dict(), best_path)
        log_row(ev)
    while tr.steps < cfg.total_steps:
        t0 = time.perf_counter()
        obs, _ = tr.env.reset(seed=int(tr.rng.integers(2**31)))
        rec = Recorder(tr.env, obs, demo=False)
        ret, n = 0.0, 0
        while True:
            a = explore(tr.learner, obs, tr.eps(), tr.rng)
            label = expert_action(tr.env, cfg.expert) if cfg.expert_labels else None
            obs, r, term, trunc, info = tr.env.step(a)
            rec.add(a, obs, r, term, info, label)
            ret, n = ret + r, n + 1
            tr.steps += 1
            bar.update(1)
            # after a resume the replay refills first (it is not checkpointed)
            if tr.steps >= cfg.learning_starts and (tr.agent.size or tr.demos.size):
                for _ in range(cfg.updates_per_step):
                    stats = tr.learner.update(tr.sample(cfg.batch))
            if tr.steps % cfg.eval_every == 0 or tr.steps == cfg.total_steps:
                tr.wall += time.perf_counter() - t0
                t0 = time.perf_counter()
                ev = tr.evaluate()
                last_eval = ev
                if tr.best is None or ev["eval_SR"] >= tr.best["eval_SR"]:
                    tr.best = ev
                    torch.save(tr.learner.q.state_dict(), best_path)
                log_row(ev)
            if tr.steps % cfg.checkpoint_every == 0:
                tr.save_checkpoint()
            if term or trunc or tr.steps >= cfg.total_steps:
                break
        tr.agent.add(rec.finish(tr.rng, cfg.her_goals))
        tr.episodes += 1
        window.append((term, n, ret))
        tr.wall += time.perf_counter() - t0
        bar.set_postfix(
            eps=f"{tr.eps():.2f}",
            succ=f"{np.mean([w[0] for w in window]):.2f}",
            loss=f"{stats.get('loss', math.nan):.3f}",
            eval=f"{last_eval.get('eval_SR', math.nan):.0f}",
        )
    bar.close()
    log.close()
    tr.save_checkpoint()
    return export(tr, torch.load(best_path, map_location="cpu", weights_only=True), refs)


def export(tr: Trainer, state: dict[str, Any], refs: dict[str, dict[str, float]]) -> Path:
    cfg = tr.cfg
    path = project_path(cfg.model)
    net = QNet(tr.spec, cfg.hidden)
    net.load_state_dict(state)
    meta = {
        "kind": "highlevel",
        "algo": "ddqn",
        "config": to_dict(cfg),
        "env_config": to_dict(tr.env_cfg),
        "config_hash": tr.config_hash(),
        "spec": dataclasses.asdict(tr.spec),
        "net": {"hidden": cfg.hidden},
        "steps": tr.steps,
        "updates": tr.learner.updates,
        "demo_episodes": cfg.demo_episodes,
        "wall_time_s": round(tr.wall, 1),
        "seed": cfg.seed,
        "eval": tr.best,
        "references": refs,
        **stamp(),
    }
    add_init(meta, tr.init_meta, tr.steps, tr.wall)
    save_model(path, net, meta)
    log = tr.run_dir / "log.csv"
    if log.exists():
        import shutil

        shutil.copyfile(log, path.with_name(path.stem + "_log.csv"))
        plot_curve(log, path.with_name(path.stem + "_curve.png"), refs)
    (tr.run_dir / "references.json").write_text(json.dumps(refs, indent=2))
    return path


def plot_ablation(runs: dict[str, Path], png: Path) -> None:
    """The paper's ablation figures: greedy return and decisions per episode on held-out maps
    against training decisions, one line per run (label -> its log.csv)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(13, 3.6))
    for label, path in runs.items():
        cols = log_columns(path)
        if cols is None:
            continue
        ev = ~np.isnan(cols["eval_SR"])  # the rows with an evaluation
        for a, k in zip(ax, ("eval_return", "eval_SR", "eval_subgoals"), strict=True):
            a.plot(cols["steps"][ev], cols[k][ev], "o-", ms=3, label=label)
    for a, t in zip(
        ax, ("return per episode", "success rate [%]", "sub-goals per episode"), strict=True
    ):
        a.set_title(t)
        a.set_xlabel("agent decisions")
        a.grid(alpha=0.3)
    ax[0].legend(fontsize=8)
    fig.suptitle("High-level ablations (plain DDQN + HER, no demonstrations; held-out maps)")
    fig.tight_layout()
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=110)
    plt.close(fig)


@dataclass(frozen=True)
class AblationRun:
    """One ablation: a label for the plot and its training config."""

    label: str
    config: str


@dataclass(frozen=True)
class AblationConfig:
    """runs: the ablations (the paper's: reward guidance, map input). figure: the plot.
    summary: final held-out scores of every run (JSON)."""

    runs: list[AblationRun]
    figure: str = "docs/figures/highlevel_ablation.png"
    summary: str = "docs/figures/highlevel_ablation.json"


def load_ablation_config(path: str | Path = "config/train/ablation.yaml") -> AblationConfig:
    return load(AblationConfig, project_path(path))


def _finished(cfg: DQNConfig) -> bool:
    meta = project_path(cfg.model).with_suffix(".json")
    return meta.exists() and json.loads(meta.read_text()).get("steps", 0) >= cfg.total_steps


def run_ablation(
    acfg: AblationConfig, resume: bool = True, progress: bool = True
) -> dict[str, dict[str, Any]]:
    """Train every ablation run (a finished one is kept; an interrupted one resumes from its
    checkpoint), re-plot after each, and write the summary; returns label -> scores."""
    logs: dict[str, Path] = {}
    summary: dict[str, dict[str, Any]] = {}
    for run in acfg.runs:
        cfg = load_dqn_config(run.config)
        run_dir = project_path(cfg.run_dir)
        if not _finished(cfg):
            again = resume and (run_dir / "checkpoint.pt").exists()
            train(cfg, resume=again, progress=progress, references=False)
        meta = json.loads(project_path(cfg.model).with_suffix(".json").read_text())
        logs[run.label] = run_dir / "log.csv"
        summary[run.label] = {
            "config": run.config,
            "steps": meta["steps"],
            "wall_time_s": meta["wall_time_s"],
            **meta["eval"],
        }
        plot_ablation(logs, project_path(acfg.figure))
    out = project_path(acfg.summary)
    tmp = out.with_suffix(".tmp")
    tmp.write_text(json.dumps(summary, indent=2))
    tmp.replace(out)
    return summary
