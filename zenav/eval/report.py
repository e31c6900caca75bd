"""``zenav report``: the paper's simulation tables and path figures, regenerated on our scenes.

The matrix (config/report.yaml): static scenes x {PPO, CPO, HRL, DWA, the map-based upper
bound}; the test site x pedestrian counts x the low-level policies; the restaurant x pedestrian
speeds x HRL with and without the safety filter. Each cell is one :func:`evaluate` run with its
own JSON-lines records under ``records`` (an interrupted report resumes where it stopped).
Cells run in ``workers`` parallel processes (spawned: Zenoh and numba must not be forked) or as
Ray tasks (``ray``: an address, or "local"). The tables, with the paper's numbers beside ours,
the command, machine and date, replace the region between ``<!-- report -->`` markers of
docs/results.md; path figures go to ``figures``.
"""

from __future__ import annotations

import concurrent.futures as cf
import datetime as dt
import itertools
import multiprocessing as mp
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from zenav.config import ROOT, load, project_path
from zenav.errors import ConfigError, ZenavError
from zenav.eval.metrics import rated_cells, with_interval
from zenav.eval.runner import PRESETS, EvalSpec, Trace, evaluate
from zenav.policy.lowlevel import load_lowlevel_config
from zenav.policy.modelfile import SUFFIX

PAPER_STATIC = {  # the paper's Table of static scenes (SR / SRN / CT / SPL / SNT)
    ("office1", "ppo"): "100 / 93 / 1.27 / 87.49 / 80.91",
    ("office1", "cpo"): "100 / 100 / 0 / 92.26 / 85.12",
    ("office1", "hrl"): "100 / 100 / 0 / 92.56 / 87.66",
    ("office2", "ppo"): "95 / 0 / 39.30 / 73.52 / 59.95",
    ("office2", "cpo"): "98 / 42 / 15.34 / 86.59 / 69.75",
    ("office2", "hrl"): "100 / 83 / 3.37 / 91.77 / 73.19",
    ("home1", "ppo"): "100 / 85 / 0.32 / 92.33 / 90.57",
    ("home1", "cpo"): "100 / 100 / 0 / 90.52 / 83.23",
    ("home1", "hrl"): "100 / 100 / 0 / 90.87 / 84.97",
    ("home2", "ppo"): "0 / 0 / 63.15 / 0 / 0",
    ("home2", "cpo"): "0 / 0 / 23.72 / 0 / 0",
    ("home2", "hrl"): "97 / 92 / 0.43 / 91.16 / 84.95",
}
PAPER_DYNAMIC = {0: "100 / 100 / 0", 5: "100 / 100 / 0", 10: "100 / 98 / 2", 15: "100 / 96 / 7"}
PAPER_RESTAURANT = {0.5: "100 / 100 / 0", 0.8: "97 / 90 / 0.15", 1.2: "95 / 78 / 0.75"}


@dataclass(frozen=True)
class Claim:
    """One of the paper's qualitative claims, tested on the report's records: cell ``better``
    beats cell ``than`` (labels of two cells run on the same seeded episodes) on ``metric``:
    SR or SRN (more episodes succeed), CT (fewer collisions)."""

    claim: str = ""
    better: str = ""
    than: str = ""
    metric: str = "SR"

    def validate(self) -> None:
        if not (self.claim and self.better and self.than):
            raise ValueError("a claim needs its text (claim) and two cell labels (better, than)")
        if self.metric not in ("SR", "SRN", "CT"):
            raise ValueError(f"a claim's metric is SR, SRN or CT, not {self.metric!r}")


@dataclass(frozen=True)
class ReportConfig:
    """episodes: per cell. static_*: scenes, presets, seed, the lidar's range noise there [m]
    (None: the sim config's; without noise a static scene's fixed-start task is one trajectory
    repeated, so its success rate moves in whole tasks), and the presets also run with the
    safety filter there (static_safety: the default graph has the filter; the paper's rows are
    compared with the runs without it). dynamic_*: the test site, its
    pedestrian counts, presets, seed, and the presets also run with the safety filter there
    (dynamic_safety: the paper's rows are the policies alone). restaurant_*: pedestrian speeds, preset, seed (with and
    without the safety filter). alone_watchdog, safety_watchdog: the learned low level's
    progress watchdog in the rows without the filter (the paper's system: the learned policies
    alone) and in those with it (as the default graph runs them); None: as
    config/lowlevel.yaml has it. records: per-cell JSON lines. figures: path pictures. results:
    the markdown file whose report region is rewritten. paper_episodes: the paper's episodes a
    scene; paper_alpha: a rate short of the paper's by more than chance at this level (and a
    claim shown at it). claims: the paper's qualitative claims, each tested on a pair of cells
    (:class:`Claim`, :func:`claims_table`)."""

    episodes: int = 100
    static_scenarios: list[str] = field(
        default_factory=lambda: ["office1", "office2", "home1", "home2"]
    )
    static_policies: list[str] = field(
        default_factory=lambda: ["ppo", "cpo", "hrl", "dwa", "oracle-cpo"]
    )
    static_seed: int = 1000
    static_lidar_noise: float | None = None
    static_safety: list[str] = field(default_factory=list)
    dynamic_scenario: str = "site30"
    dynamic_peds: list[int] = field(default_factory=lambda: [0, 5, 10, 15])
    dynamic_policies: list[str] = field(default_factory=lambda: ["cpo", "ppo", "dwa"])
    dynamic_seed: int = 2000
    dynamic_safety: list[str] = field(default_factory=list)
    restaurant_scenario: str = "restaurant"
    restaurant_speeds: list[float] = field(default_factory=lambda: [0.5, 0.8, 1.2])
    restaurant_policy: str = "hrl"
    restaurant_seed: int = 3000
    alone_watchdog: bool | None = False
    safety_watchdog: bool | None = None
    records: str = "runs/report"
    figures: str = "docs/figures"
    results: str = "docs/results.md"
    paper_episodes: int = 100
    paper_alpha: float = 0.05
    claims: list[Claim] = field(default_factory=list)

    def validate(self) -> None:
        if self.paper_episodes < 1 or not 0.0 < self.paper_alpha < 1.0:
            raise ValueError(
                f"need paper_episodes >= 1 and paper_alpha in (0, 1), not "
                f"{self.paper_episodes} and {self.paper_alpha}"
            )


def load_report_config(path: str = "config/report.yaml") -> ReportConfig:
    return load(ReportConfig, ROOT / path)


@dataclass(frozen=True)
class Cell:
    section: str
    label: str
    policy: str
    spec: EvalSpec


def cells(cfg: ReportConfig, episodes: int, scenario: str | None = None) -> list[Cell]:
    """Every run of the report (``scenario``: a user's scene, run like the static ones)."""
    out: list[Cell] = []

    def add(
        section: str, name: str, policy: str, sc: str, seed: int, filtered: bool, **kw: Any
    ) -> None:
        """The cell of ``policy`` alone and, when ``filtered``, a second with the filter."""
        hl, ll = PRESETS[policy]
        for safety in (False, True) if filtered else (False,):
            label = f"{name} {policy}{' +safety' if safety else ''}"
            watchdog = cfg.safety_watchdog if safety else cfg.alone_watchdog
            spec = EvalSpec(sc, hl, ll, episodes, seed, safety=safety, watchdog=watchdog, **kw)
            out.append(Cell(section, label, policy, spec))

    for sc in [scenario] if scenario else cfg.static_scenarios:
        for p in cfg.static_policies:
            filtered = p in cfg.static_safety
            add(
                "static",
                Path(sc).stem,
                p,
                sc,
                cfg.static_seed,
                filtered,
                lidar_noise=cfg.static_lidar_noise,
            )
    if scenario:
        return out
    dyn, rest = cfg.dynamic_scenario, cfg.restaurant_scenario
    for n in cfg.dynamic_peds:
        for p in cfg.dynamic_policies:
            add(
                "dynamic",
                f"{dyn} peds={n}",
                p,
                dyn,
                cfg.dynamic_seed,
                p in cfg.dynamic_safety,
                peds=n,
            )
    for v in cfg.restaurant_speeds:
        add(
            "restaurant",
            f"{rest} v={v}",
            cfg.restaurant_policy,
            rest,
            cfg.restaurant_seed,
            True,
            ped_speed=v,
        )
    return out


def slug(text: str) -> str:
    """A file-name-safe form of a cell label or scene name (``procedural:4000000 hrl`` ->
    ``procedural_4000000_hrl``)."""
    return text.replace(" ", "_").replace(":", "_").replace("=", "").replace("+", "")


def records_path(cfg: ReportConfig, cell: Cell) -> Path:
    return project_path(cfg.records) / f"{slug(cell.label)}.jsonl"


def run_cell(spec: EvalSpec, records: str) -> dict[str, Any]:
    """One cell (in a worker process or a Ray task): its summary, with each episode's outcome
    in episode order (``outcomes``: success, collisions) for the paired tests of the claims."""
    summary, episodes = evaluate(spec, Path(records), progress=False)
    summary["outcomes"] = {
        "success": [e.success for e in episodes],
        "collisions": [e.collisions for e in episodes],
    }
    return summary


def run_cells(
    cfg: ReportConfig, todo: list[Cell], workers: int, ray_address: str | None, progress: bool
) -> dict[str, dict[str, Any]]:
    from tqdm import tqdm

    results: dict[str, dict[str, Any]] = {}
    bar = tqdm(total=len(todo), desc="report", unit="cell", disable=not progress)
    if ray_address is not None:
        try:
            import ray
        except ImportError as e:
            raise ZenavError("--ray needs Ray: pip install 'zenav[scale]'") from e

        local = ray_address == "local"
        started = not ray.is_initialized()
        if started:
            ray.init(
                address=None if local else ray_address,
                num_cpus=max(workers, 1) if local else None,
                include_dashboard=False,
                log_to_driver=False,
            )
        try:
            task = ray.remote(run_cell)
            refs = {c.label: task.remote(c.spec, str(records_path(cfg, c))) for c in todo}
            for label, ref in refs.items():
                results[label] = ray.get(ref)
                bar.update(1)
        finally:
            if started:
                ray.shutdown()
    elif workers <= 1:
        for c in todo:
            results[c.label] = run_cell(c.spec, str(records_path(cfg, c)))
            bar.update(1)
            bar.set_postfix_str(c.label)
    else:
        pool = worker_pool(workers)
        try:
            futs = {pool.submit(run_cell, c.spec, str(records_path(cfg, c))): c for c in todo}
            for f in cf.as_completed(futs):
                results[futs[f].label] = f.result()
                bar.update(1)
                bar.set_postfix_str(futs[f].label)
        finally:
            # interrupted: drop what has not started; the workers leave when this process does
            pool.shutdown(wait=False, cancel_futures=True)
    bar.close()
    return results


def exit_with_parent(parent: int, poll_s: float = 0.5) -> None:
    """Pool initializer: end this worker when ``parent`` is gone (killed, not only stopped),
    so an interrupted report never leaves workers running. Finished episodes are on disk."""
    import os
    import threading
    import time

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(poll_s)
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def worker_pool(workers: int) -> cf.ProcessPoolExecutor:
    """Spawned worker processes that exit with this one."""
    import os

    return cf.ProcessPoolExecutor(
        workers,
        mp_context=mp.get_context("spawn"),
        initializer=exit_with_parent,
        initargs=(os.getpid(),),
    )


def _row(label: str, m: dict[str, Any], paper: str = "") -> str:
    mpd = m.get("min_ped_distance", float("inf"))
    mpd_s = "–" if mpd is None or not np.isfinite(mpd) else f"{mpd:.2f}"
    return (
        f"| {label} | {rated_cells(m)} | "
        f"{m['SNT']:.2f} | {m.get('interventions', 0):.1f} | {mpd_s} | "
        f"{m.get('stuck_time', 0):.1f} | {paper or '–'} |"
    )


HEADER = (
    "| run | SR | SRN | CT | SPL | SNT | interventions / ep | min. distance to pedestrians [m] "
    "| time stuck / ep [s] | paper (SR / SRN / CT / SPL / SNT) |\n"
    "|---|---|---|---|---|---|---|---|---|---|"
)


def watchdogs(cfg: ReportConfig) -> tuple[bool, bool]:
    """Whether the learned low level's progress watchdog runs in the rows without and with the
    safety filter, from the report's settings and config/lowlevel.yaml's ``watchdog:``."""
    configured = load_lowlevel_config().watchdog.enabled
    return tuple(  # type: ignore[return-value]
        configured if asked is None else asked
        for asked in (cfg.alone_watchdog, cfg.safety_watchdog)
    )


def watchdog_note(cfg: ReportConfig) -> str:
    """The sentence saying which rows run the progress watchdog (:func:`watchdogs`)."""
    alone, filtered = ("on" if w else "off" for w in watchdogs(cfg))
    return (
        f"The learned low level's progress watchdog (DWA drives where the policy makes no "
        f"progress, docs/design.md) is {alone} in the rows without the safety filter and "
        f"{filtered} in the rows with it (+safety)."
    )


def interval_note(res: dict[str, dict[str, Any]]) -> str:
    """The sentence saying what the bracketed intervals are (none where no summary has any)."""
    levels = {m["interval_level"] for m in res.values() if "interval_level" in m}
    if not levels:
        return ""
    level = ", ".join(f"{100 * lv:g} %" for lv in sorted(levels))
    return (
        f"In brackets, each cell's {level} interval: Wilson's score interval for SR and SRN, a "
        f"BCa bootstrap over the cell's episodes for CT and SPL (config/eval.yaml)."
    )


def markdown(cfg: ReportConfig, todo: list[Cell], res: dict[str, dict[str, Any]], cmd: str) -> str:
    from zenav.bench import machine

    info = machine()
    out = [
        f"Generated by `{cmd}` on {info['cpu']}, {info['cores']} cores; {dt.date.today()}; "
        f"commit {info['commit']}. In one process, fast backend; episode i of a cell uses seed "
        f"(section seed) + i. Extra columns beyond the paper: safety interventions per episode, "
        f"the closest the robot's surface came to a pedestrian's over the cell, and time spent "
        f"nearly still away from the goal. {watchdog_note(cfg)} {interval_note(res)}",
        "",
    ]
    noise = "" if cfg.static_lidar_noise is None else f" --lidar-noise {cfg.static_lidar_noise}"

    def also(presets: list[str], why: str = "") -> str:
        return f" (and {', '.join(presets)} with the safety filter{why})" if presets else ""

    deployed = load_lowlevel_config().watchdog.enabled
    as_deployed = ", as the default graph runs it"
    if watchdogs(cfg)[1] != deployed:
        as_deployed += (
            ", less its progress watchdog" if deployed else ", with the progress watchdog"
        )
    titles = {
        "static": "### Static scenes"
        + also(cfg.static_safety, as_deployed)
        + f" (`--seed {cfg.static_seed}{noise}`)",
        "dynamic": f"### {cfg.dynamic_scenario}: pedestrians crossing, low-level policies alone"
        + also(cfg.dynamic_safety)
        + f" (`--seed {cfg.dynamic_seed}`)",
        "restaurant": f"### {cfg.restaurant_scenario}: 23 pedestrians, HRL with and without the "
        f"safety filter (`--seed {cfg.restaurant_seed}`)",
    }
    out += ["### The models in `models/`", "", models_table(ROOT / "models"), ""]
    for section in ("static", "dynamic", "restaurant"):
        rows = [c for c in todo if c.section == section]
        if not rows:
            continue
        out += [titles[section], "", HEADER]
        for c in rows:
            out.append(_row(c.label, res[c.label], "" if c.spec.safety else paper_row(c)))
        out.append("")
    out += against_paper(cfg, todo, res)
    out += claims_table(cfg, res)
    return "\n".join(out)


def paired_test(better: dict[str, list[Any]], than: dict[str, list[Any]], metric: str) -> float:
    """One-sided p-value that cell ``better`` beats cell ``than`` on ``metric`` only by chance,
    from their per-episode ``outcomes`` on the same episodes. SR, SRN: the exact McNemar test
    (a binomial test on the episodes where exactly one of the two succeeds); CT: Wilcoxon's
    signed-rank test on the per-episode collision counts. 1 where nothing tells them apart."""
    from scipy import stats

    if metric == "CT":
        d = np.asarray(than["collisions"], np.float64) - np.asarray(better["collisions"])
        if not d.any():
            return 1.0
        return float(stats.wilcoxon(d, alternative="greater").pvalue)

    def wins(o: dict[str, list[Any]]) -> np.ndarray:
        ok = np.asarray(o["success"], bool)
        return ok & (np.asarray(o["collisions"]) == 0) if metric == "SRN" else ok

    a, b = wins(better), wins(than)
    only_a, only_b = int((a & ~b).sum()), int((b & ~a).sum())
    if only_a + only_b == 0:
        return 1.0
    return float(stats.binomtest(only_a, only_a + only_b, 0.5, alternative="greater").pvalue)


def check_claims(cfg: ReportConfig, todo: list[Cell]) -> None:
    """Refuse, before any episode runs, a claim that names a cell the matrix does not have."""
    labels = [c.label for c in todo]
    for i, claim in enumerate(cfg.claims):
        for side in ("better", "than"):
            if getattr(claim, side) not in labels:
                raise ConfigError(
                    "config/report.yaml",
                    f"claims[{i}].{side}",
                    f"no cell is labelled {getattr(claim, side)!r}; the cells are: "
                    + ", ".join(labels),
                )


def claims_table(cfg: ReportConfig, res: dict[str, dict[str, Any]]) -> list[str]:
    """The paper's qualitative claims (``cfg.claims``) each tested on its two cells' episodes
    (:func:`paired_test`): shown below ``cfg.paper_alpha``. Claims whose cells this report did
    not run (or ran without per-episode outcomes) are left out."""
    rows = []
    for c in cfg.claims:
        a, b = res.get(c.better, {}), res.get(c.than, {})
        if "outcomes" not in a or "outcomes" not in b:
            continue
        if len(a["outcomes"]["success"]) != len(b["outcomes"]["success"]):
            continue  # not the same episodes
        p = paired_test(a["outcomes"], b["outcomes"], c.metric)
        digits = 2 if c.metric == "CT" else 0
        rows.append(
            f"| {c.claim} | {c.better} against {c.than} | {c.metric} "
            f"{a[c.metric]:.{digits}f} against {b[c.metric]:.{digits}f} | "
            f"{'McNemar, exact' if c.metric != 'CT' else 'Wilcoxon signed-rank'} | {p:.2g} | "
            f"{'shown' if p < cfg.paper_alpha else 'not shown'} |"
        )
    if not rows:
        return []
    return [
        "### The paper's claims, tested",
        "",
        f"Each claim on two cells run on the same seeded episodes, paired episode by episode "
        f"(one-sided: p is the probability of a difference at least this large in the claim's "
        f"favour by chance alone); shown below {cfg.paper_alpha:g}.",
        "",
        "| claim | cells | ours | test | p | reading |",
        "|---|---|---|---|---|---|",
        *rows,
        "",
    ]


def paper_row(c: Cell) -> str:
    """The paper's figures for the stack a cell runs (SR / SRN / CT, and SPL / SNT where its
    table has them; "" where it has none), whether or not the cell adds the safety filter."""
    if c.section == "static":
        return PAPER_STATIC.get((Path(c.spec.scenario).stem, c.policy), "")
    if c.section == "dynamic" and c.policy == "cpo":
        return PAPER_DYNAMIC.get(c.spec.peds or 0, "")
    if c.section == "restaurant":
        return PAPER_RESTAURANT.get(c.spec.ped_speed or 0.0, "")
    return ""


def rate_against(ours: float, episodes: int, paper: float, paper_episodes: int) -> float:
    """One-sided p-value that our success rate [%] over ``episodes`` is lower than the paper's
    over ``paper_episodes`` by more than chance: Fisher's exact test (scipy's), 1 where ours is
    not lower."""
    from scipy import stats

    k, kp = round(ours * episodes / 100), round(paper * paper_episodes / 100)
    if k * paper_episodes >= kp * episodes:
        return 1.0
    table = [[k, episodes - k], [kp, paper_episodes - kp]]
    return float(stats.fisher_exact(table, alternative="less").pvalue)


def against_paper(cfg: ReportConfig, todo: list[Cell], res: dict[str, dict[str, Any]]) -> list[str]:
    """The table of our rates beside the paper's for every cell whose stack the paper has a
    row for (those with the safety filter beside the paper's row of the same stack): SR and
    SRN with their intervals, and whether a rate short of the paper's is short by more than
    chance (:func:`rate_against` below ``cfg.paper_alpha``)."""
    rows = [c for c in todo if paper_row(c) and c.label in res]
    if not rows:
        return []
    out = [
        "### Against the paper",
        "",
        f"Our SR and SRN beside the paper's for the same stack (its tables: "
        f"{cfg.paper_episodes} episodes a scene). Where ours is lower, p is the one-sided "
        f"probability of a gap at least that large by chance alone (Fisher's exact test on "
        f"the two counts); below {cfg.paper_alpha:g} the gap is called real. SPL and CT have "
        f"no such test: the paper gives no spread for them.",
        "",
        "| run | SR (ours, interval) | paper | SRN (ours, interval) | paper | reading |",
        "|---|---|---|---|---|---|",
    ]
    for c in rows:
        m = res[c.label]
        figures = [float(x) for x in paper_row(c).split(" / ")]
        reading = []
        for key, paper in (("SR", figures[0]), ("SRN", figures[1])):
            if m[key] >= paper:
                continue
            p = rate_against(m[key], int(m["episodes"]), paper, cfg.paper_episodes)
            verdict = "short" if p < cfg.paper_alpha else "short within chance"
            reading.append(f"{key} {verdict} (p = {p:.2g})")
        out.append(
            f"| {c.label} | {with_interval(m, 'SR', 0, 0)} | {figures[0]:g} | "
            f"{with_interval(m, 'SRN', 0, 0)} | {figures[1]:g} | "
            f"{'; '.join(reading) or 'matched or beaten'} |"
        )
    out.append("")
    return out


def models_table(models: Path) -> str:
    """The model files, from their metadata: whether the stack runs them by default (the
    files config/highlevel.yaml and config/lowlevel.yaml name; the low level's crowd models
    among moving objects) or they are kept candidates, how each was trained and how it scored
    on held-out maps during training."""
    import json

    from zenav.config import project_path
    from zenav.planning.highlevel import load_highlevel_config
    from zenav.policy.lowlevel import load_lowlevel_config

    lcfg = load_lowlevel_config()
    defaults = {project_path(load_highlevel_config().model).resolve()} | {
        project_path(f).resolve() for f in lcfg.models.values()
    }
    crowd = {project_path(f).resolve() for f in lcfg.crowd.models.values()}
    out = [
        "| model | role | algorithm | steps | wall time | steps/s | held-out evaluation in training | trained |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for meta_path in sorted(models.glob("*.json")):
        m = json.loads(meta_path.read_text())
        ev = m.get("eval") or {}
        if m.get("kind") == "highlevel":
            refs = m.get("references", {})
            score = (
                f"SR {ev.get('eval_SR', float('nan')):.0f} %, {ev.get('eval_subgoals', float('nan')):.1f} "
                f"sub-goals/episode (A* oracle {refs.get('oracle', {}).get('SR', float('nan')):.0f} %, "
                f"random {refs.get('random', {}).get('SR', float('nan')):.0f} %)"
            )
            steps = f"{m['demo_episodes']} demos, {m['updates']} updates, {m['steps']} decisions"
            rate = "–"
        else:
            score = (
                f"sub-goals reached {100 * ev.get('eval_success', float('nan')):.0f} %, with a "
                f"contact {100 * ev.get('eval_collision_eps', float('nan')):.0f} %"
            )
            steps = f"{m['steps']:,}"
            rate = f"{m.get('steps_per_s', float('nan')):.0f}"
        pt = meta_path.with_suffix(SUFFIX)
        role = "kept"
        if pt.resolve() in defaults:
            role = "**default**"
        elif pt.resolve() in crowd:
            role = "**default** among moving objects"
        out.append(
            f"| `{pt.name}` | {role} | {m['algo']} | {steps} | "
            f"{m['wall_time_s'] / 60:.0f} min | {rate} | {score} | {m['date']}, {m['commit']} |"
        )
    return "\n".join(out)


def write_region(path: Path, body: str) -> None:
    text = path.read_text() if path.exists() else "# Results\n"
    start, end = "<!-- report -->", "<!-- /report -->"
    block = f"{start}\n{body}\n{end}"
    if start in text and end in text:
        text = text[: text.index(start)] + block + text[text.index(end) + len(end) :]
    else:
        text = text.rstrip() + "\n\n## The paper's tables, regenerated\n\n" + block + "\n"
    tmp = path.with_suffix(".tmp")
    tmp.write_text(text)
    tmp.replace(path)


# -- figures ------------------------------------------------------------------------------


COLORS = {
    "hrl": "#d62728",
    "cpo": "#1f77b4",
    "ppo": "#2ca02c",
    "dwa": "#9467bd",
    "oracle-cpo": "#7f7f7f",
    "hrl-ppo": "#ff7f0e",
}


def path_figure(
    scenario: str,
    policies: list[str],
    seed: int,
    out: Path,
    peds: int | None = None,
    lidar_noise: float | None = None,
    ped_speed: float | None = None,
    safety: tuple[bool, ...] = (False,),
    watchdog: tuple[bool | None, bool | None] = (None, None),
) -> Path:
    """All policies' paths of one seeded episode on one map (the paper's path figures), each
    without and/or with the safety filter (``safety``; dashed with it); pedestrians' tracks
    (of the first run) coloured by time when there are any. ``watchdog``: the learned low
    level's progress watchdog without and with the filter (None: as config/lowlevel.yaml has
    it)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from zenav.eval.runner import load_eval_config, make_stack, run_episode
    from zenav.planning.oracle import Oracle, load_oracle_config
    from zenav.sim.world import load_sim_config, make_world, with_lidar_noise
    from zenav.worlds.draw import draw_scenario
    from zenav.worlds.scenario import load_scenario

    sc = load_scenario(scenario)
    ax = draw_scenario(sc, tasks=False, routes=False)
    oracle = Oracle(load_oracle_config())
    cfg = load_eval_config()
    sim = with_lidar_noise(load_sim_config(), lidar_noise)
    ped_trace: np.ndarray | None = None
    for p, filtered in itertools.product(policies, safety):
        hl, ll = PRESETS[p]
        world = make_world("fast", sc, sim)
        tr = Trace()
        stack = make_stack(hl, ll, filtered, watchdog=watchdog[filtered])
        ep = run_episode(
            world, stack, oracle, cfg, 0, seed, peds=peds, ped_speed=ped_speed, trace=tr
        )
        xy = np.array(tr.poses)[:, :2]
        ax.plot(
            xy[:, 0],
            xy[:, 1],
            "--" if filtered else "-",
            color=COLORS.get(p, "k"),
            lw=2,
            label=f"{p}{' +safety' if filtered else ''}: "
            f"{'reached' if ep.success else ep.reason}, {ep.collisions} coll.",
        )
        if ped_trace is None and tr.pedestrians and len(tr.pedestrians[0]):
            ped_trace = np.array(tr.pedestrians)
        ax.plot(*ep.start[:2], "ko", ms=7)
        ax.plot(*ep.goal, "k*", ms=14)
    if ped_trace is not None:
        T = len(ped_trace)
        for k in range(ped_trace.shape[1]):
            ax.scatter(
                ped_trace[:, k, 0],
                ped_trace[:, k, 1],
                c=np.arange(T) * sim.dt,
                cmap="viridis",
                s=2,
                alpha=0.5,
            )
    ax.legend(loc="upper right", fontsize=8)
    walkers = peds if peds is not None else sc.pedestrians.count
    ax.set_title(
        f"{Path(scenario).stem}, seed {seed}"
        + (f", {walkers} pedestrians" if walkers else "")
        + (f" at {ped_speed} m/s" if walkers and ped_speed is not None else "")
        + (" (tracks coloured by time)" if walkers else "")
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    ax.figure.savefig(out, dpi=100, bbox_inches="tight")
    plt.close(ax.figure)
    return out


def report(
    cfg: ReportConfig,
    episodes: int | None = None,
    workers: int = 1,
    scenario: str | None = None,
    ray_address: str | None = None,
    figures: bool = True,
    progress: bool = True,
    write: bool = True,
    cmd: str = "zenav report",
) -> dict[str, dict[str, Any]]:
    n = episodes or cfg.episodes
    todo = cells(cfg, n, scenario)
    if scenario is None:  # the whole matrix: every claim must name two of its cells
        check_claims(cfg, todo)
    res = run_cells(cfg, todo, workers, ray_address, progress)
    if write:
        write_region(project_path(cfg.results), markdown(cfg, todo, res, cmd))
    if figures:
        fig_dir = project_path(cfg.figures)
        watchdog = (cfg.alone_watchdog, cfg.safety_watchdog)  # as the tables' rows run
        scenes = [scenario] if scenario else cfg.static_scenarios
        for sc in scenes:
            path_figure(
                sc,
                cfg.static_policies,
                cfg.static_seed,
                fig_dir / f"paths_{slug(Path(sc).stem)}.png",
                lidar_noise=cfg.static_lidar_noise,
                watchdog=watchdog,
            )
        if not scenario:
            path_figure(
                cfg.dynamic_scenario,
                cfg.dynamic_policies,
                cfg.dynamic_seed,
                fig_dir / f"paths_{cfg.dynamic_scenario}.png",
                peds=max(cfg.dynamic_peds),
                watchdog=watchdog,
            )
            path_figure(  # the paper's dynamic-experiment figure: the hierarchy among the diners
                cfg.restaurant_scenario,
                [cfg.restaurant_policy],
                cfg.restaurant_seed,
                fig_dir / f"paths_{slug(Path(cfg.restaurant_scenario).stem)}.png",
                ped_speed=max(cfg.restaurant_speeds),
                safety=(False, True),
                watchdog=watchdog,
            )
    return res
