"""Low-level policy training: CPO (the paper's) and PPO (its baseline) on the same env and net.

``zenav train lowlevel --algo cpo|ppo`` runs :func:`train`. Each iteration collects
``rollout_steps`` ticks from every env, computes GAE advantages for the reward and the cost
(each with its own critic; a truncated episode bootstraps from its final observation), updates
the actor (a CPO step or PPO epochs) and both critics, logs one CSV row, and every
``eval_every`` iterations evaluates the deterministic policy on held-out maps. A checkpoint
(actor, critics, optimizers, counters) is written every ``checkpoint_every`` iterations and at
the end; ``--resume`` continues from it. The best evaluated actor is exported to
``models/lowlevel_<algo>.safetensors`` with its metadata, curve and log.
"""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from zenav.config import load, project_path, to_dict
from zenav.policy.modelfile import check_model_path
from zenav.policy.nets import Actor, Critic, read_actor, save_model
from zenav.train import cpo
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
from zenav.train.lowlevel_env import (
    LowLevelEnvConfig,
    MapPool,
    SubgoalVecEnv,
    load_env_config,
)


@dataclass(frozen=True)
class PPOConfig:
    """lr: actor learning rate; clip: ratio clip; epochs, minibatch: passes and minibatch size
    over a rollout; ent_coef: entropy bonus; max_grad_norm; target_kl: stop the epochs early
    past 1.5x this KL; cost_penalty: weight of the cost advantage in the objective (0: plain
    PPO, the paper's baseline)."""

    lr: float = 3e-4
    clip: float = 0.2
    epochs: int = 10
    minibatch: int = 1024
    ent_coef: float = 0.0
    max_grad_norm: float = 0.5
    target_kl: float = 0.02
    cost_penalty: float = 0.0


@dataclass(frozen=True)
class CPOConfig:
    """delta: KL trust region; cost_limit: allowed cost per step (contact ticks per tick);
    damping: added to the Fisher products; cg_iters; fisher_fraction: share of the batch used
    for Fisher products; backtrack_coef, backtrack_iters: line search. cross_fit: the step's
    predicted cost changes from two halves of the batch (by env) against each other instead
    of from the whole batch against itself, whose estimate is biased by each sample's own
    reward-cost product (:func:`zenav.train.cpo.cross_estimates`); the reward side stays
    TRPO's."""

    delta: float = 0.02
    cost_limit: float = 0.002
    damping: float = 0.1
    cg_iters: int = 10
    fisher_fraction: float = 0.25
    backtrack_coef: float = 0.8
    backtrack_iters: int = 10
    cross_fit: bool = False


@dataclass(frozen=True)
class TrainConfig:
    """algo: cpo | ppo. env: env config file. seed. total_steps: env steps (ticks x envs).
    rollout_steps: ticks per env per iteration. gamma, lam: reward discount and GAE lambda;
    cost_gamma, cost_lam: the same for the cost. hidden: actor and critic widths (three layers
    in all). log_std: initial action log std. critic_lr, critic_epochs, critic_minibatch.
    curriculum_frac: share of training over which the pedestrian cap ramps from
    ``curriculum_start`` to the env's maximum. eval_every (iterations), eval_episodes,
    eval_seed. checkpoint_every (iterations). threads: torch threads. tensorboard: also log
    to TensorBoard event files in ``run_dir/tb`` (beside ``log.csv``). run_dir: where logs and
    checkpoints go. model: where the exported model goes. init: a model file whose actor
    starts the training (fine-tuning; "" = from scratch); its metadata is carried into the
    new model's. critic_warmup: first iterations that fit only the critics (fresh critics
    under a trained actor would otherwise steer its first steps with noise). select_episodes:
    0 exports the best of the periodic evaluations; more keeps every evaluated actor in
    ``run_dir/snapshots`` and, at the end, exports the one of the ``select_top`` best there
    that scores best on this many fresh held-out episodes (seed ``select_seed``): a periodic
    evaluation of a hundred or two episodes cannot tell the actors of one run apart."""

    algo: str = "cpo"
    env: str = "config/train/lowlevel_env.yaml"
    seed: int = 0
    total_steps: int = 4_000_000
    rollout_steps: int = 128
    gamma: float = 0.99
    lam: float = 0.95
    cost_gamma: float = 0.99
    cost_lam: float = 0.95
    hidden: list[int] = field(default_factory=lambda: [256, 256])
    log_std: float = -0.5
    critic_lr: float = 1e-3
    critic_epochs: int = 5
    critic_minibatch: int = 1024
    curriculum_frac: float = 0.5
    curriculum_start: int = 2
    eval_every: int = 10
    eval_episodes: int = 96
    eval_seed: int = 12345
    checkpoint_every: int = 10
    threads: int = 2
    tensorboard: bool = True
    run_dir: str = "runs/lowlevel_cpo"
    model: str = "models/lowlevel_cpo.safetensors"
    init: str = ""
    critic_warmup: int = 0
    select_episodes: int = 0
    select_top: int = 10
    select_seed: int = 54321
    ppo: PPOConfig = field(default_factory=PPOConfig)
    cpo: CPOConfig = field(default_factory=CPOConfig)

    def validate(self) -> None:
        if self.algo not in ("cpo", "ppo"):
            raise ValueError(f"algo must be cpo or ppo, not {self.algo!r}")
        if self.total_steps < 1 or self.rollout_steps < 1 or len(self.hidden) != 2:
            raise ValueError("need total_steps, rollout_steps >= 1 and two hidden widths")
        if self.select_episodes < 0 or self.select_top < 1:
            raise ValueError("select_episodes >= 0 and select_top >= 1")
        check_model_path(Path(self.model))


def validate_with_env(cfg: TrainConfig, env_cfg: LowLevelEnvConfig) -> None:
    """Check a training config alone and against the env config it will run on."""
    cfg.validate()
    if cfg.algo == "cpo" and cfg.cpo.cross_fit and env_cfg.num_envs < 2:
        raise ValueError("cpo.cross_fit splits each batch by env: it needs num_envs >= 2")


def load_train_config(path: str | Path) -> TrainConfig:
    return load(TrainConfig, project_path(path))


# -- rollouts ------------------------------------------------------------------------------


@dataclass
class Batch:
    obs: torch.Tensor
    act: torch.Tensor
    logp: torch.Tensor
    adv: torch.Tensor
    cadv: torch.Tensor
    ret: torch.Tensor
    cret: torch.Tensor
    mean: torch.Tensor
    std: torch.Tensor
    cost_rate: float


def gae(
    rew: np.ndarray,
    val: np.ndarray,
    next_val: np.ndarray,
    done: np.ndarray,
    gamma: float,
    lam: float,
) -> tuple[np.ndarray, np.ndarray]:
    """GAE over [T, N] arrays. ``next_val`` is V(s_{t+1}) already zeroed at terminations and
    taken from the final observation at truncations; ``done`` cuts the trace."""
    T = rew.shape[0]
    adv = np.zeros_like(rew)
    last = np.zeros(rew.shape[1])
    for t in reversed(range(T)):
        delta = rew[t] + gamma * next_val[t] - val[t]
        last = delta + gamma * lam * (1.0 - done[t]) * last
        adv[t] = last
    return adv, adv + val


class Trainer:
    def __init__(self, cfg: TrainConfig, env_cfg: LowLevelEnvConfig) -> None:
        validate_with_env(cfg, env_cfg)
        self.cfg = cfg
        self.env_cfg = env_cfg
        torch.set_num_threads(cfg.threads)
        torch.manual_seed(cfg.seed)
        self.env = SubgoalVecEnv(env_cfg, seed=cfg.seed)
        self.spec = self.env.feature_spec
        d = self.spec.obs_dim
        self.actor = Actor(d, cfg.hidden, cfg.log_std)
        self.init_meta: dict[str, Any] = {}
        if cfg.init:
            path = project_path(cfg.init)
            start, meta = read_actor(path, self.spec, cfg.hidden)
            self.actor.load_state_dict(start.state_dict())
            self.init_meta = init_record(cfg.init, meta)
        self.critic = Critic(d, cfg.hidden)
        self.cost_critic = Critic(d, cfg.hidden)
        self.critic_opt = torch.optim.Adam(
            list(self.critic.parameters()) + list(self.cost_critic.parameters()), lr=cfg.critic_lr
        )
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=cfg.ppo.lr)
        self.iteration = 0
        self.steps = 0
        self.wall = 0.0
        self.best: dict[str, float] | None = None
        self.run_dir = project_path(cfg.run_dir)
        self.obs: np.ndarray | None = None
        self._eval_maps: MapPool | None = None

    # -- bookkeeping --

    def state(self) -> dict[str, Any]:
        return {
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "cost_critic": self.cost_critic.state_dict(),
            "critic_opt": self.critic_opt.state_dict(),
            "actor_opt": self.actor_opt.state_dict(),
            "iteration": self.iteration,
            "steps": self.steps,
            "wall": self.wall,
            "best": self.best,
            "config_hash": self.config_hash(),
        }

    def config_hash(self) -> str:
        return resume_hash(self.cfg, self.env_cfg)

    def save_checkpoint(self) -> None:
        save_checkpoint(self.state(), self.run_dir)

    def load_checkpoint(self) -> None:
        st = load_checkpoint(self.run_dir, self.config_hash())
        self.actor.load_state_dict(st["actor"])
        self.critic.load_state_dict(st["critic"])
        self.cost_critic.load_state_dict(st["cost_critic"])
        self.critic_opt.load_state_dict(st["critic_opt"])
        self.actor_opt.load_state_dict(st["actor_opt"])
        self.iteration, self.steps, self.wall = st["iteration"], st["steps"], st["wall"]
        self.best = st["best"]
        # the env's own state is not checkpointed: it continues on a fresh, seeded stream
        self.env.rng = np.random.default_rng([self.cfg.seed, self.iteration])

    def curriculum(self) -> int:
        lo, hi = self.cfg.curriculum_start, self.env_cfg.pedestrians[1]
        frac = min(1.0, self.steps / max(1.0, self.cfg.curriculum_frac * self.cfg.total_steps))
        return int(round(lo + frac * (hi - lo)))

    # -- collecting --

    @torch.no_grad()
    def collect(self) -> tuple[Batch, dict[str, float]]:
        cfg, env = self.cfg, self.env
        env.set_max_pedestrians(self.curriculum())
        if self.obs is None:
            self.obs, _ = env.reset(seed=int(env.rng.integers(2**31)))
        T, N, D = cfg.rollout_steps, env.num_envs, self.spec.obs_dim
        obs = np.zeros((T, N, D), np.float32)
        act = np.zeros((T, N, 2), np.float32)
        logp = np.zeros((T, N), np.float32)
        rew = np.zeros((T, N))
        cost = np.zeros((T, N))
        done = np.zeros((T, N))
        val = np.zeros((T, N))
        cval = np.zeros((T, N))
        nval = np.zeros((T, N))
        ncval = np.zeros((T, N))
        ep_ret: list[float] = []
        ep_cost: list[float] = []
        ep_contact: list[float] = []
        ep_ok: list[bool] = []
        # the critics' values of this tick's observation are last tick's of the next one
        v_next: tuple[np.ndarray, np.ndarray] | None = None
        for t in range(T):
            o = torch.as_tensor(self.obs)
            dist = self.actor.dist(o)
            a = dist.sample()
            obs[t] = self.obs
            act[t] = a.numpy()
            logp[t] = dist.log_prob(a).sum(-1).numpy()
            if v_next is None:
                v_next = self.critic(o).numpy(), self.cost_critic(o).numpy()
            val[t], cval[t] = v_next
            self.obs, r, term, trunc, info = env.step(act[t])
            rew[t], cost[t] = r, info["cost"]
            done[t] = term | trunc
            no = torch.as_tensor(self.obs)
            v_next = self.critic(no).numpy(), self.cost_critic(no).numpy()
            nval[t], ncval[t] = v_next
            if "done_index" in info:
                idx = info["done_index"]
                fo = torch.as_tensor(info["final_obs"])
                keep = ~term[idx]  # truncated: bootstrap from the final observation
                nval[t, idx] = self.critic(fo).numpy() * keep
                ncval[t, idx] = self.cost_critic(fo).numpy() * keep
                ep_ret += info["episode_return"].tolist()
                ep_cost += info["episode_cost"].tolist()
                ep_contact += info["episode_contact"].tolist()
                ep_ok += term[idx].tolist()
        adv, ret = gae(rew, val, nval, done, cfg.gamma, cfg.lam)
        cadv, cret = gae(cost, cval, ncval, done, cfg.cost_gamma, cfg.cost_lam)
        self.steps += T * N
        o = torch.as_tensor(obs.reshape(-1, D))
        with torch.no_grad():
            d0 = self.actor.dist(o)
        batch = Batch(
            obs=o,
            act=torch.as_tensor(act.reshape(-1, 2)),
            logp=torch.as_tensor(logp.reshape(-1)),
            adv=torch.as_tensor(adv.reshape(-1), dtype=torch.float32),
            cadv=torch.as_tensor(cadv.reshape(-1), dtype=torch.float32),
            ret=torch.as_tensor(ret.reshape(-1), dtype=torch.float32),
            cret=torch.as_tensor(cret.reshape(-1), dtype=torch.float32),
            mean=d0.mean,
            std=d0.stddev,
            cost_rate=float(cost.mean()),
        )
        stats = {
            "cost_rate": float(cost.mean()),
            "episodes": float(len(ep_ok)),
            "ep_return": float(np.mean(ep_ret)) if ep_ret else math.nan,
            "ep_cost": float(np.mean(ep_cost)) if ep_cost else math.nan,
            "success": float(np.mean(ep_ok)) if ep_ok else math.nan,
            "collision_eps": float(np.mean(np.array(ep_contact) > 0)) if ep_contact else math.nan,
            "contact_rate": float(np.mean(np.array(ep_contact))) if ep_contact else math.nan,
            "max_peds": float(env.max_peds),
        }
        return batch, stats

    # -- updates --

    def update_critics(self, b: Batch) -> dict[str, float]:
        cfg = self.cfg
        n = len(b.obs)
        losses = []
        for _ in range(cfg.critic_epochs):
            perm = torch.randperm(n)
            for i in range(0, n, cfg.critic_minibatch):
                j = perm[i : i + cfg.critic_minibatch]
                loss = ((self.critic(b.obs[j]) - b.ret[j]) ** 2).mean() + (
                    (self.cost_critic(b.obs[j]) - b.cret[j]) ** 2
                ).mean()
                self.critic_opt.zero_grad()
                loss.backward()
                self.critic_opt.step()
                losses.append(loss.item())
        return {"critic_loss": float(np.mean(losses))}

    def kl(self, b: Batch, idx: torch.Tensor | slice = slice(None)) -> torch.Tensor:
        new = self.actor.dist(b.obs[idx])
        old = torch.distributions.Normal(b.mean[idx], b.std[idx])
        return torch.distributions.kl_divergence(old, new).sum(-1).mean()

    def update_ppo(self, b: Batch) -> dict[str, float]:
        p = self.cfg.ppo
        adv = (b.adv - b.adv.mean()) / (b.adv.std() + 1e-8)
        if p.cost_penalty:
            adv = adv - p.cost_penalty * (b.cadv - b.cadv.mean())
        n = len(b.obs)
        kl = 0.0
        epochs = 0
        for _ in range(p.epochs):
            perm = torch.randperm(n)
            for i in range(0, n, p.minibatch):
                j = perm[i : i + p.minibatch]
                dist = self.actor.dist(b.obs[j])
                lp = dist.log_prob(b.act[j]).sum(-1)
                ratio = torch.exp(lp - b.logp[j])
                surr = torch.min(
                    ratio * adv[j], torch.clamp(ratio, 1 - p.clip, 1 + p.clip) * adv[j]
                )
                loss = -surr.mean() - p.ent_coef * dist.entropy().sum(-1).mean()
                self.actor_opt.zero_grad()
                loss.backward()
                torch.nn.utils.clip_grad_norm_(self.actor.parameters(), p.max_grad_norm)
                self.actor_opt.step()
            epochs += 1
            with torch.no_grad():
                kl = float(self.kl(b))
            if kl > 1.5 * p.target_kl:
                break
        return {"kl": kl, "epochs": float(epochs)}

    def update_cpo(self, b: Batch) -> dict[str, float]:
        c_cfg = self.cfg.cpo
        params = list(self.actor.parameters())
        flat = torch.nn.utils.parameters_to_vector
        adv = (b.adv - b.adv.mean()) / (b.adv.std() + 1e-8)
        cadv = b.cadv - b.cadv.mean()

        def surrogates() -> tuple[torch.Tensor, torch.Tensor]:
            lp = self.actor.dist(b.obs).log_prob(b.act).sum(-1)
            ratio = torch.exp(lp - b.logp)
            return (ratio * adv).mean(), (ratio * cadv).mean()

        surr, csurr = surrogates()
        n = len(b.obs)
        sub = torch.randperm(n)[: max(1, int(n * c_cfg.fisher_fraction))]

        def fvp(x: torch.Tensor) -> torch.Tensor:
            kl = self.kl(b, sub)
            grads = flat(torch.autograd.grad(kl, params, create_graph=True))
            hv = flat(torch.autograd.grad(torch.dot(grads, x), params))
            return hv + c_cfg.damping * x

        def solve(x: torch.Tensor) -> torch.Tensor:
            return cpo.conjugate_gradient(fvp, x, c_cfg.cg_iters)

        c = b.cost_rate - c_cfg.cost_limit
        if c_cfg.cross_fit:
            # halves by env (its ticks are correlated in time, two envs' far less)
            half = (torch.arange(n) % self.env.num_envs) % 2 == 0
            gs: list[torch.Tensor] = []
            bs: list[torch.Tensor] = []
            for m in (half, ~half):
                lp = self.actor.dist(b.obs[m]).log_prob(b.act[m]).sum(-1)
                ratio = torch.exp(lp - b.logp[m])
                gs.append(
                    flat(torch.autograd.grad((ratio * adv[m]).mean(), params, retain_graph=True))
                )
                bs.append(flat(torch.autograd.grad((ratio * cadv[m]).mean(), params)))
            vs = (solve(gs[0]), solve(gs[1]))
            ws = (solve(bs[0]), solve(bs[1]))
            v, w = 0.5 * (vs[0] + vs[1]), 0.5 * (ws[0] + ws[1])
            hv, hw = fvp(v), fvp(w)
            gram = ((float(v @ hv), float(v @ hw)), (float(v @ hw), float(w @ hw)))
            # the reward side as TRPO's (its best step is v, whatever the estimate's scale);
            # the cost side honest, since whether and how far to turn from v depends on it
            bpair = (bs[0], bs[1])
            e = (cpo.cross_estimates(bpair, vs), cpo.cross_estimates(bpair, ws))
            alpha, beta, case = cpo.subspace_step(gram[0], e, gram, c, c_cfg.delta)
            x = alpha * v + beta * w
            # in the dual's terms, x = (v - nu w) / lam
            lam, nu = (1 / alpha, -beta / alpha) if alpha > 0 else (0.0, -beta)
            dual = cpo.Dual(lam, nu, case)
        else:
            g = flat(torch.autograd.grad(surr, params, retain_graph=True))
            bgrad = flat(torch.autograd.grad(csurr, params))
            v, w = solve(g), solve(bgrad)
            q, r, s = float(torch.dot(g, v)), float(torch.dot(bgrad, v)), float(torch.dot(bgrad, w))
            dual = cpo.solve_dual(q, r, s, c, c_cfg.delta)
            x = cpo.step_direction(v, w, dual)
        old = flat(params).detach().clone()
        old_surr, old_csurr = surr.item(), csurr.item()
        accepted = -1
        with torch.no_grad():
            for k in range(c_cfg.backtrack_iters):
                torch.nn.utils.vector_to_parameters(old + (c_cfg.backtrack_coef**k) * x, params)
                ns, nc = surrogates()
                kl = float(self.kl(b))
                # cross-fitted, the surrogates of the batch the step came from are the biased
                # measure the step avoided: only the trust region is checked
                improved = c_cfg.cross_fit or dual.case == 0 or float(ns) >= old_surr
                cost_ok = c_cfg.cross_fit or float(nc) - old_csurr <= max(-c, 0.0)
                if kl <= c_cfg.delta and improved and cost_ok and math.isfinite(float(ns)):
                    accepted = k
                    break
            else:
                torch.nn.utils.vector_to_parameters(old, params)
                kl = 0.0
        return {
            "kl": kl,
            "case": float(dual.case),
            "lam": dual.lam,
            "nu": dual.nu,
            "c": c,
            "backtracks": float(accepted),
        }

    # -- evaluation --

    @torch.no_grad()
    def evaluate(
        self, episodes: int | None = None, seed: int | None = None, actor: Actor | None = None
    ) -> dict[str, float]:
        """Deterministic policy on held-out maps at the full pedestrian range, fixed seed: the
        first ``episodes / num_envs`` episodes of every env (not the first to finish, which
        would leave out the slow ones, long episodes being the failures and the cautious)."""
        cfg = self.cfg
        k = episodes or cfg.eval_episodes
        seed = cfg.eval_seed if seed is None else seed
        actor = actor or self.actor
        env = SubgoalVecEnv(self.env_cfg, seed=seed, evaluation=True, pool=self._eval_maps)
        self._eval_maps = env.pool  # every evaluation runs on the same held-out maps
        obs, _ = env.reset(seed=seed)
        per = -(-k // env.num_envs)
        counts = np.zeros(env.num_envs, np.int64)
        ok: list[bool] = []
        contact: list[float] = []
        rets: list[float] = []
        ticks: list[int] = []
        while (counts < per).any():
            obs, _, term, _, info = env.step(actor(torch.as_tensor(obs)).numpy())
            for j, e in enumerate(info.get("done_index", ())):
                if counts[e] < per:
                    counts[e] += 1
                    ok.append(bool(term[e]))
                    contact.append(float(info["episode_contact"][j]))
                    rets.append(float(info["episode_return"][j]))
                    ticks.append(int(info["episode_length"][j]))
        return {
            "eval_success": float(np.mean(ok)),
            "eval_collision_eps": float(np.mean(np.array(contact) > 0)),
            "eval_return": float(np.mean(rets)),
            "eval_ticks": float(np.mean(ticks)),
        }

    @staticmethod
    def score(ev: dict[str, float]) -> float:
        """Success without collision: the quantity the paper's SRN rewards."""
        return ev["eval_success"] - ev["eval_collision_eps"]


FIELDS = [
    "iteration",
    "steps",
    "wall_s",
    "steps_per_s",
    "updates_per_s",
    "max_peds",
    "episodes",
    "ep_return",
    "ep_cost",
    "success",
    "collision_eps",
    "cost_rate",
    "contact_rate",
    "kl",
    "log_std",
    "critic_loss",
    "case",
    "lam",
    "nu",
    "c",
    "backtracks",
    "epochs",
    "eval_success",
    "eval_collision_eps",
    "eval_return",
    "eval_ticks",
]


def plot_curve(csv_path: Path, png: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = log_columns(csv_path)
    if cols is None:
        return

    steps = cols["steps"] / 1e6
    fig, ax = plt.subplots(1, 3, figsize=(13, 3.6))
    ax[0].plot(steps, cols["ep_return"], lw=1, label="training")
    ax[0].plot(steps, cols["eval_return"], "o", ms=3, label="evaluation")
    ax[0].set_title("return per sub-goal")
    ax[1].plot(steps, cols["success"], lw=1, label="training")
    ax[1].plot(steps, cols["eval_success"], "o", ms=3, label="evaluation (held-out maps)")
    ax[1].set_title("sub-goals reached")
    ax[1].set_ylim(0, 1.02)
    ax[2].plot(steps, cols["collision_eps"], lw=1, label="training")
    ax[2].plot(steps, cols["eval_collision_eps"], "o", ms=3, label="evaluation")
    ax2 = ax[2].twinx()
    ax2.plot(steps, cols["max_peds"], color="0.6", lw=1, ls="--")
    ax2.set_ylabel("pedestrian cap (dashed)")
    ax[2].set_title("episodes with a collision")
    for a in ax:
        a.set_xlabel("env steps [M]")
        a.grid(alpha=0.3)
    ax[1].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=110)
    plt.close(fig)


def export(trainer: Trainer, best_state: dict[str, Any], ev: dict[str, float]) -> Path:
    """Write the model file, its metadata twin, training log and curve next to it."""
    cfg = trainer.cfg
    path = project_path(cfg.model)
    actor = Actor(trainer.spec.obs_dim, cfg.hidden, cfg.log_std)
    actor.load_state_dict(best_state)
    meta = {
        "kind": "lowlevel",
        "algo": cfg.algo,
        "config": to_dict(cfg),
        "env_config": to_dict(trainer.env_cfg),
        "config_hash": trainer.config_hash(),
        "spec": dataclasses.asdict(trainer.spec),
        "net": {"hidden": list(cfg.hidden)},
        "steps": trainer.steps,
        "iterations": trainer.iteration,
        "wall_time_s": round(trainer.wall, 1),
        "steps_per_s": round(trainer.steps / max(trainer.wall, 1e-9), 1),
        "seed": cfg.seed,
        "eval": ev,
        **stamp(),
    }
    add_init(meta, trainer.init_meta, trainer.steps, trainer.wall)
    save_model(path, actor, meta)
    log = trainer.run_dir / "log.csv"
    if log.exists():
        shutil.copyfile(log, path.with_name(path.stem + "_log.csv"))
        plot_curve(log, path.with_name(path.stem + "_curve.png"), f"{cfg.algo.upper()} low-level")
    return path


def train(
    cfg: TrainConfig,
    env_cfg: LowLevelEnvConfig | None = None,
    resume: bool = False,
    progress: bool = True,
) -> Path:
    """Train to ``cfg.total_steps`` and export the best evaluated actor; returns its path."""
    from tqdm import tqdm

    env_cfg = env_cfg or load_env_config(cfg.env)
    tr = Trainer(cfg, env_cfg)
    best_path = tr.run_dir / "best.pt"
    if resume:
        tr.load_checkpoint()
    log = TrainLog(tr.run_dir, FIELDS, tr.steps if resume else None, cfg.tensorboard)
    if not resume:
        (tr.run_dir / "config.json").write_text(
            json.dumps({"train": to_dict(cfg), "env": to_dict(env_cfg)}, indent=2)
        )
    bar = tqdm(
        total=cfg.total_steps,
        initial=min(tr.steps, cfg.total_steps),
        unit="step",
        unit_scale=True,
        disable=not progress,
        desc=f"train lowlevel {cfg.algo}",
    )
    last_eval: dict[str, float] = tr.best or {}
    while tr.steps < cfg.total_steps:
        t0 = time.perf_counter()
        batch, stats = tr.collect()
        t1 = time.perf_counter()
        upd: dict[str, float] = {}
        if tr.iteration >= cfg.critic_warmup:
            upd = tr.update_cpo(batch) if cfg.algo == "cpo" else tr.update_ppo(batch)
        upd.update(tr.update_critics(batch))
        t2 = time.perf_counter()
        tr.iteration += 1
        tr.wall += t2 - t0
        row: dict[str, Any] = {
            "iteration": tr.iteration,
            "steps": tr.steps,
            "wall_s": round(tr.wall, 2),
            "steps_per_s": round(len(batch.obs) / (t2 - t0), 1),
            "updates_per_s": round(1.0 / max(t2 - t1, 1e-9), 3),
            "log_std": tr.actor.log_std.mean().item(),
            **stats,
            **upd,
        }
        if tr.iteration % cfg.eval_every == 0 or tr.steps >= cfg.total_steps:
            te = time.perf_counter()
            ev = tr.evaluate()
            tr.wall += time.perf_counter() - te
            row.update(ev)
            last_eval = ev
            if tr.best is None or tr.score(ev) >= tr.score(tr.best):
                tr.best = ev
                torch.save(tr.actor.state_dict(), best_path)
            if cfg.select_episodes:
                snap = tr.run_dir / "snapshots" / f"{tr.steps:09d}.pt"
                snap.parent.mkdir(exist_ok=True)
                torch.save({"state": tr.actor.state_dict(), "eval": ev, "steps": tr.steps}, snap)
        log.write(row)
        if tr.iteration % cfg.checkpoint_every == 0:
            tr.save_checkpoint()
        bar.update(len(batch.obs))
        bar.set_postfix(
            ret=f"{stats['ep_return']:.2f}",
            cost=f"{stats['cost_rate']:.4f}",
            succ=f"{stats['success']:.2f}",
            peds=int(stats["max_peds"]),
            eval=f"{last_eval.get('eval_success', math.nan):.2f}",
        )
    bar.close()
    log.close()
    tr.save_checkpoint()
    if cfg.select_episodes:
        best, ev = select_snapshot(tr, progress)
        return export(tr, best, ev)
    best = torch.load(best_path, map_location="cpu", weights_only=True)
    return export(tr, best, tr.best or {})


def select_snapshot(tr: Trainer, progress: bool = False) -> tuple[dict[str, Any], dict[str, Any]]:
    """The kept actor that scores best on ``select_episodes`` fresh held-out episodes, among
    the ``select_top`` best by their periodic evaluation; (its weights, its evaluation, with
    every candidate's scores under ``candidates``)."""
    from tqdm import tqdm

    cfg = tr.cfg
    snaps = [
        torch.load(p, map_location="cpu", weights_only=True)
        for p in sorted((tr.run_dir / "snapshots").glob("*.pt"))
    ]
    if not snaps:
        raise ValueError(f"{tr.run_dir / 'snapshots'}: no kept actors to select from")
    snaps.sort(key=lambda sn: (tr.score(sn["eval"]), sn["steps"]), reverse=True)
    actor = Actor(tr.spec.obs_dim, cfg.hidden, cfg.log_std)
    rows: list[dict[str, Any]] = []
    for sn in tqdm(snaps[: cfg.select_top], desc="selecting", disable=not progress):
        actor.load_state_dict(sn["state"])
        ev = tr.evaluate(cfg.select_episodes, cfg.select_seed, actor)
        rows.append({"steps": sn["steps"], "periodic": sn["eval"], **ev})
    pick = max(range(len(rows)), key=lambda i: (tr.score(rows[i]), rows[i]["steps"]))
    chosen = snaps[pick]
    out = {**rows[pick], "episodes": cfg.select_episodes, "candidates": rows}
    return chosen["state"], out
