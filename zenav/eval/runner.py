"""In-process evaluation: seeded episodes through the same cores the services run.

World (fast backend by default) -> Perception -> HighLevel (sub-goal policy + update rule) ->
LowLevel (motion policy) -> World. Per-episode records are appended as JSON lines so an
interrupted run resumes where it stopped.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from zenav.config import ROOT, config_hash, load, to_dict
from zenav.errors import ConfigError
from zenav.eval.metrics import Episode, intervals, summarize
from zenav.perception.core import Perception, PerceptionConfig, load_perception_config
from zenav.planning.highlevel import (
    MAP_POLICIES,
    HighLevel,
    HighLevelConfig,
    OraclePathPolicy,
    OracleSectorPolicy,
    load_highlevel_config,
    make_subgoal_policy,
)
from zenav.planning.oracle import Oracle, load_oracle_config
from zenav.policy.lowlevel import (
    LowLevelConfig,
    LowLevelObs,
    load_lowlevel_config,
    make_motion_policy,
    subgoal_in_robot_frame,
    with_policy,
)
from zenav.safety.core import SafetyFilter, load_safety_config
from zenav.sim.world import World, load_sim_config, make_world, with_lidar_noise
from zenav.worlds.scenario import episode_scenario, load_scenario, resolve

#: Policy presets: which sub-goal policy and motion policy make a named stack.
PRESETS: dict[str, tuple[str, str]] = {
    "dwa": ("direct", "dwa"),
    "cpo": ("direct", "cpo"),
    "ppo": ("direct", "ppo"),
    "hrl": ("ddqn", "cpo"),
    "hrl-ppo": ("ddqn", "ppo"),
    "oracle-cpo": ("oracle", "cpo"),
    "oracle-sectors-cpo": ("oracle-sectors", "cpo"),
    "local-cpo": ("local", "cpo"),
}


@dataclass(frozen=True)
class EvalConfig:
    """time_limit_factor, min_time_s: an episode's time limit is max(min_time_s, factor x
    shortest path / max speed) [s of sim time]. backend: "fast" or "pybullet". stuck_speed:
    below this speed [m/s] away from the goal the robot counts as stuck. interval_level,
    bootstrap_resamples, bootstrap_seed: the summary's intervals (:func:`intervals`)."""

    backend: str = "fast"
    time_limit_factor: float = 4.0
    min_time_s: float = 60.0
    stuck_speed: float = 0.05
    interval_level: float = 0.95
    bootstrap_resamples: int = 2000
    bootstrap_seed: int = 0

    def validate(self) -> None:
        if not 0.0 < self.interval_level < 1.0:
            raise ValueError(f"interval_level must lie in (0, 1), not {self.interval_level}")
        if self.bootstrap_resamples < 100:
            raise ValueError(f"bootstrap_resamples must be >= 100, not {self.bootstrap_resamples}")


def load_eval_config(path: str = "config/eval.yaml") -> EvalConfig:
    return load(EvalConfig, ROOT / path)


@dataclass
class Stack:
    """The cores of one navigation stack (``safety`` None: no filter)."""

    perception: Perception
    highlevel: HighLevel
    lowlevel: Any
    pcfg: PerceptionConfig
    hcfg: HighLevelConfig
    lcfg: LowLevelConfig
    safety: SafetyFilter | None = None


def make_stack(
    highlevel: str,
    lowlevel: str,
    safety: bool = False,
    highlevel_model: str = "",
    lowlevel_model: str = "",
    crowd_model: str = "",
    tie_margin: float | None = None,
    watchdog: bool | None = None,
) -> Stack:
    """The cores of one stack. highlevel_model / lowlevel_model / crowd_model: weights to run
    instead of those config/highlevel.yaml and config/lowlevel.yaml name ("": those; a crowd
    model "none": no crowd switch). tie_margin: the ddqn policy's instead of
    config/highlevel.yaml's (None: that one). watchdog: the learned low level's progress
    watchdog on or off instead of as config/lowlevel.yaml has it (None: as it has it)."""
    import dataclasses

    pcfg = load_perception_config()
    hcfg = dataclasses.replace(load_highlevel_config(), policy=highlevel)
    if tie_margin is not None:
        hcfg = dataclasses.replace(hcfg, tie_margin=tie_margin)
        try:
            hcfg.validate()
        except ValueError as e:
            raise ConfigError("tie_margin", "", f"{e}, not {tie_margin}") from None
    lcfg = with_policy(load_lowlevel_config(), lowlevel, lowlevel_model, crowd_model)
    if watchdog is not None:
        lcfg = dataclasses.replace(
            lcfg, watchdog=dataclasses.replace(lcfg.watchdog, enabled=watchdog)
        )
    if highlevel_model:
        if highlevel != "ddqn":
            raise ConfigError(
                "highlevel_model",
                "",
                f"a sub-goal model file needs the ddqn sub-goal policy, not {highlevel!r}",
            )
        hcfg = dataclasses.replace(hcfg, model=highlevel_model)
    return Stack(
        Perception(pcfg),
        HighLevel(hcfg, pcfg, make_subgoal_policy(hcfg, pcfg)),
        make_motion_policy(lcfg, pcfg),
        pcfg,
        hcfg,
        lcfg,
        SafetyFilter(load_safety_config()) if safety else None,
    )


@dataclass
class Trace:
    """What happened in one episode, for pictures: poses float[T, 3], sub-goals float[K, 2],
    pedestrians float[T, P, 4], collision flags bool[T]."""

    poses: list[np.ndarray] = field(default_factory=list)
    subgoals: list[tuple[float, float]] = field(default_factory=list)
    pedestrians: list[np.ndarray] = field(default_factory=list)
    collisions: list[bool] = field(default_factory=list)


def run_episode(
    world: World,
    stack: Stack,
    oracle: Oracle,
    cfg: EvalConfig,
    index: int,
    seed: int,
    task: int | None = None,
    peds: int | None = None,
    ped_speed: float | None = None,
    trace: Trace | None = None,
) -> Episode:
    """One seeded episode; returns its record (and fills ``trace`` if given)."""
    start, goal = world.reset(seed, task=task, peds=peds, ped_speed=ped_speed)
    sp = oracle.shortest(
        world.scenario, (float(start[0]), float(start[1])), (float(goal[0]), float(goal[1]))
    )
    shortest = sp.length if sp.reachable else float(np.hypot(*(goal - start[:2])))
    vmax = world.robot.v_max
    limit = max(cfg.min_time_s, cfg.time_limit_factor * shortest / vmax)
    hl = stack.highlevel
    if isinstance(hl.policy, OraclePathPolicy):  # the map-based upper bound knows the path
        grid = oracle.grid(world.scenario)
        hl.policy.set_path(sp.path, grid.line_of_sight)
    if isinstance(hl.policy, OracleSectorPolicy):  # the mask's upper bound knows A* distances
        hl.policy.set_distance(oracle.grid(world.scenario).distance_field(*map(float, goal)).value)
    hl.set_goal(float(goal[0]), float(goal[1]), index, time_limit_s=limit)
    stack.lowlevel.reset()
    if stack.safety is not None:
        stack.safety.reset()
    angles = stack.pcfg.angles()
    rb = world.robot
    path = 0.0
    prev = world.pose[:2].copy()
    success, reason = False, "time limit"
    min_ped, stuck = math.inf, 0.0
    while True:
        perc = stack.perception.process_lidar(world.scan(), rb)
        x, y, yaw, v, w = world.odom()
        dec = hl.step(world.time, (x, y, yaw), perc.lomap, perc.mask, perc.update_distance)
        hl.see((x, y, yaw), perc.lomap)  # the next tick takes the last leg if this map shows it
        if trace is not None:
            trace.poses.append(world.pose.copy())
            trace.pedestrians.append(world.truth().pedestrians)
            trace.collisions.append(world.in_collision)
            if dec.new:
                trace.subgoals.append((dec.x, dec.y))
        if dec.state == "reached":
            success, reason = True, "reached"
            break
        if dec.state == "failed":
            break
        cmd = (0.0, 0.0)
        if dec.active:
            sub = subgoal_in_robot_frame((x, y, yaw), dec.x, dec.y)
            obs = LowLevelObs(
                perc.ranges, perc.pooled, perc.points, v, w, sub, (x, y, yaw), world.time
            )
            cmd = stack.lowlevel.act(obs)
        if stack.safety is not None:
            t = world.time
            verdict = stack.safety.step(
                cmd[0], cmd[1], t, perc.ranges, angles, (x, y, yaw), t, t, (v, w)
            )
            cmd = (verdict.v, verdict.w)
        world.step(*cmd)
        path += float(np.hypot(*(world.pose[:2] - prev)))
        prev = world.pose[:2].copy()
        crowd = world.truth().pedestrians
        if len(crowd):
            gap = np.hypot(crowd[:, 0] - world.pose[0], crowd[:, 1] - world.pose[1]).min()
            min_ped = min(min_ped, float(gap) - rb.radius - world.peds.radius)
        if abs(world.twist[0]) < cfg.stuck_speed and dec.distance > hl.cfg.goal_tolerance:
            stuck += world.config.dt
    return Episode(
        index=index,
        seed=seed,
        success=success,
        collisions=int(world.collisions),
        path_length=path,
        time=float(world.time),
        shortest_length=float(shortest),
        v_max=vmax,
        subgoals=hl.count,
        start=(float(start[0]), float(start[1]), float(start[2])),
        goal=(float(goal[0]), float(goal[1])),
        reason=reason,
        interventions=stack.safety.interventions if stack.safety is not None else 0,
        min_ped_distance=min_ped,
        stuck_time=stuck,
    )


@dataclass(frozen=True)
class EvalSpec:
    """One evaluation run: what to run and where to keep its records."""

    scenario: str
    highlevel: str
    lowlevel: str
    episodes: int
    seed: int
    peds: int | None = None
    ped_speed: float | None = None
    backend: str = "fast"
    task: int | None = None
    safety: bool = False
    graph: bool = False
    lidar_noise: float | None = None
    highlevel_model: str = ""
    lowlevel_model: str = ""
    crowd_model: str = ""
    tie_margin: float | None = None  # the ddqn policy's (None: config/highlevel.yaml's)
    watchdog: bool | None = None  # the learned low level's (None: as config/lowlevel.yaml has it)

    def weights(self) -> dict[str, str]:
        """Content hashes of the model files this run loads (:func:`model_fingerprints`)."""
        return model_fingerprints(
            self.highlevel,
            self.lowlevel,
            self.highlevel_model,
            self.lowlevel_model,
            self.crowd_model,
        )

    def effective_tie_margin(self) -> float:
        """The ddqn policy's tie margin this run has (given, else config/highlevel.yaml's);
        0 for other sub-goal policies."""
        if self.highlevel != "ddqn":
            return 0.0
        return (
            self.tie_margin if self.tie_margin is not None else load_highlevel_config().tie_margin
        )

    def key(self, weights: dict[str, str] | None = None) -> str:
        """Identifies the run's records (a resumed run must match it): the spec, the content
        of its scenario file, the weights it runs (``weights``: :meth:`weights`, computed
        when not given), DWA's settings where it runs (the learned low level's watchdog's too,
        when on), with the filter, config/safety.yaml's settings, and every other setting an
        episode's course depends on (:func:`episode_configs`: the time limit, the sim,
        perception, the sub-goal rule, ...), so records of a model since retrained, of a
        scenario since edited under the same name (its pedestrians drawn otherwise, say), or of
        any of those settings since changed, are never reused. (Spec options added later and
        left unset are left out of it.) Settings of the summary alone (its intervals) are not
        in it: a summary is recomputed from the records."""
        import hashlib

        d = {k: v for k, v in to_dict(self).items() if k != "episodes"}
        d["scenario_file"] = hashlib.sha256(resolve(self.scenario).read_bytes()).hexdigest()[:16]
        if d["lidar_noise"] is None:
            del d["lidar_noise"]
        d["tie_margin"] = self.effective_tie_margin()
        if not d["tie_margin"]:  # the plain argmax, as records before the option had it
            del d["tie_margin"]
        for k in ("highlevel_model", "lowlevel_model", "crowd_model"):
            if not d[k]:
                del d[k]
        del d["watchdog"]  # what runs counts (below), not how it was asked for
        d["weights"] = self.weights() if weights is None else weights
        lcfg = load_lowlevel_config()
        if self.lowlevel == "dwa":  # so is a DWA since retuned (the classical policy's weights)
            d["dwa_config"] = config_hash(to_dict(lcfg.dwa))
        elif self.lowlevel in lcfg.models and (
            lcfg.watchdog.enabled if self.watchdog is None else self.watchdog
        ):  # the watchdog as it runs, asked for or configured (off: as before it existed)
            watchdog = {**to_dict(lcfg.watchdog), "enabled": True}
            d["watchdog"] = config_hash({"watchdog": watchdog, "dwa": to_dict(lcfg.dwa)})
        if self.safety:  # a filter since retuned or changed is a new run too
            sc = to_dict(load_safety_config())
            if not sc["slide"]["enabled"]:  # off: the filter as before the stage existed
                del sc["slide"]
            d["safety_config"] = config_hash(sc)
        d["configs"] = config_hash(episode_configs())
        return config_hash(d)


def episode_configs() -> dict[str, Any]:
    """The rest of what an episode's course depends on, as configured (for the records' key,
    :meth:`EvalSpec.key`): the time limit, the sim and its robots, perception, the sub-goal
    rule, the low level's settings, the tie-break's local planner and the map oracle (the
    shortest path SPL divides by). Left to the key's other entries: the weights (hashed by
    content, so their paths are left out here), DWA and the watchdog (only where they run),
    the filter (only with it) and what the spec itself says (sub-goal policy, tie margin)."""
    from zenav.planning.local import load_local_planner_config
    from zenav.sim.robot import load_robot

    ecfg, sim = load_eval_config(), load_sim_config()
    hl = to_dict(load_highlevel_config())
    for k in ("policy", "tie_margin", "model"):
        del hl[k]
    lcfg = load_lowlevel_config()
    ll = to_dict(lcfg)
    for k in ("policy", "models", "dwa", "watchdog"):
        del ll[k]
    del ll["crowd"]["models"]
    return {
        "eval": {k: getattr(ecfg, k) for k in ("time_limit_factor", "min_time_s", "stuck_speed")},
        "sim": to_dict(sim),
        "robots": {name: to_dict(load_robot(name)) for name in sorted({sim.robot, lcfg.robot})},
        "perception": to_dict(load_perception_config()),
        "highlevel": hl,
        "lowlevel": ll,
        "local_planner": to_dict(load_local_planner_config()),
        "oracle": to_dict(load_oracle_config()),
    }


def model_fingerprints(
    highlevel: str,
    lowlevel: str,
    highlevel_model: str = "",
    lowlevel_model: str = "",
    crowd_model: str = "",
) -> dict[str, str]:
    """Content hashes of the model files a stack loads (none for the classical policies);
    the ``*_model`` files instead of the configured ones where given, and the learned low
    level's crowd model where one runs (``crowd:``, or ``crowd_model``; "none": none)."""
    import hashlib

    from zenav.config import project_path

    files = {}
    if highlevel == "ddqn":
        files["highlevel"] = highlevel_model or load_highlevel_config().model
    lcfg = load_lowlevel_config()
    if lowlevel in lcfg.models:
        files["lowlevel"] = lowlevel_model or lcfg.models[lowlevel]
        crowd = crowd_model or lcfg.crowd.models.get(lowlevel, "")
        if crowd and crowd != "none":
            files["lowlevel_crowd"] = crowd
    return {
        k: hashlib.sha256(project_path(f).read_bytes()).hexdigest()[:16] for k, f in files.items()
    }


def read_records(path: Path, key: str) -> dict[int, Episode]:
    """Episodes already recorded for run ``key`` (a torn last line is ignored)."""
    done: dict[int, Episode] = {}
    if not path.exists():
        return done
    for line in path.read_text().splitlines():
        try:
            d = json.loads(line)
        except json.JSONDecodeError:
            continue
        if d.get("run") != key:
            continue
        ep = d["episode"]
        ep["start"], ep["goal"] = tuple(ep["start"]), tuple(ep["goal"])
        done[int(ep["index"])] = Episode(**ep)
    return done


class Worlds:
    """The world of each episode's scenario, built when the scenario changes (a generated
    scenario has a new map every episode; a file or shipped one keeps its world)."""

    def __init__(self, backend: str, sim: Any) -> None:
        self.backend, self.sim = backend, sim
        self.name: str | None = None
        self.world: World | None = None

    def get(self, name: str) -> World:
        if self.world is None or name != self.name:
            self.close()
            self.world, self.name = make_world(self.backend, load_scenario(name), self.sim), name
        return self.world

    def close(self) -> None:
        if self.world is not None:
            self.world.close()
            self.world = None


def evaluate(
    spec: EvalSpec, records: Path | None = None, progress: bool = True
) -> tuple[dict[str, Any], list[Episode]]:
    """Run (or resume) an evaluation, in one process or through the launched graph
    (``spec.graph``); return the summary and the episodes."""
    import contextlib
    import dataclasses

    from tqdm import tqdm

    cfg = dataclasses.replace(load_eval_config(), backend=spec.backend)
    oracle = Oracle(load_oracle_config())
    weights = spec.weights()  # the model files are hashed once per run
    key = spec.key(weights)
    done = read_records(records, key) if records else {}
    episodes: list[Episode] = []
    with contextlib.ExitStack() as stack_ctx:
        if spec.graph:
            from zenav.eval.graph import GraphEvaluator

            if spec.highlevel in MAP_POLICIES:
                raise ConfigError(
                    "graph",
                    "",
                    f"the {spec.highlevel!r} sub-goal reference knows the map and runs in one "
                    "process only (the highlevel service has no map); drop --graph",
                )
            if spec.highlevel_model or spec.lowlevel_model or spec.crowd_model:
                raise ConfigError(
                    "graph",
                    "",
                    "--graph runs the services with the weights config/highlevel.yaml and "
                    "config/lowlevel.yaml name; point `model:` / `models:` there instead of "
                    "giving a model file",
                )
            if spec.tie_margin is not None:
                raise ConfigError(
                    "graph",
                    "",
                    "--graph runs the highlevel service with config/highlevel.yaml's "
                    "tie_margin; set it there instead of giving --tie-margin",
                )

            settings = ""
            if spec.watchdog is not None:  # the lowlevel service reads it from a file
                import tempfile

                tmp = Path(stack_ctx.enter_context(tempfile.TemporaryDirectory()))
                settings = str(tmp / "lowlevel.yaml")
                Path(settings).write_text(
                    "base: config/lowlevel.yaml\n"
                    f"watchdog: {{enabled: {'true' if spec.watchdog else 'false'}}}\n"
                )
            ge = stack_ctx.enter_context(
                GraphEvaluator(
                    spec.highlevel,
                    spec.lowlevel,
                    spec.safety,
                    cfg.backend,
                    lidar_noise=spec.lidar_noise,
                    lowlevel_config=settings,
                )
            )

            def one(i: int) -> Episode:
                return ge.run(
                    episode_scenario(spec.scenario, i),
                    oracle,
                    cfg,
                    i,
                    spec.seed + i,
                    spec.task,
                    spec.peds,
                    spec.ped_speed,
                )[0]
        else:
            sim = with_lidar_noise(load_sim_config(), spec.lidar_noise)
            worlds = Worlds(cfg.backend, sim)
            stack_ctx.callback(worlds.close)
            stack = make_stack(
                spec.highlevel,
                spec.lowlevel,
                spec.safety,
                spec.highlevel_model,
                spec.lowlevel_model,
                spec.crowd_model,
                spec.tie_margin,
                spec.watchdog,
            )

            def one(i: int) -> Episode:
                return run_episode(
                    worlds.get(episode_scenario(spec.scenario, i)),
                    stack,
                    oracle,
                    cfg,
                    i,
                    spec.seed + i,
                    spec.task,
                    spec.peds,
                    spec.ped_speed,
                )

        bar: Any = range(spec.episodes)
        if progress:
            bar = tqdm(
                bar,
                desc=f"{spec.scenario}/{spec.highlevel}+{spec.lowlevel}"
                + (" (graph)" if spec.graph else ""),
                unit="ep",
            )
        for i in bar:
            if i in done:
                episodes.append(done[i])
                continue
            ep = one(i)
            episodes.append(ep)
            if records is not None:
                records.parent.mkdir(parents=True, exist_ok=True)
                with records.open("a") as f:
                    f.write(json.dumps({"run": key, "episode": ep.to_dict()}) + "\n")
            if progress:
                m = summarize(episodes)
                bar.set_postfix(SR=f"{m['SR']:.0f}", CT=f"{m['CT']:.2f}")
    summary: dict[str, Any] = dict(summarize(episodes))
    summary["intervals"] = intervals(
        episodes, cfg.interval_level, cfg.bootstrap_resamples, cfg.bootstrap_seed
    )
    summary["interval_level"] = cfg.interval_level
    summary.update(
        {
            "scenario": spec.scenario,
            "highlevel": spec.highlevel,
            "lowlevel": spec.lowlevel,
            "seed": spec.seed,
            "backend": cfg.backend,
            "peds": spec.peds,
            "ped_speed": spec.ped_speed,
            "safety": spec.safety,
            "graph": spec.graph,
            "lidar_noise": spec.lidar_noise,
            "tie_margin": spec.effective_tie_margin(),
            "weights": weights,
            **{
                k: v
                for k in ("highlevel_model", "lowlevel_model", "crowd_model")
                if (v := getattr(spec, k))
            },
        }
    )
    if not all(math.isfinite(float(summary[k])) for k in ("SR", "SRN", "CT", "SPL", "SNT")):
        raise RuntimeError("non-finite metric")
    return summary, episodes
