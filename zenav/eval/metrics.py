"""The paper's navigation metrics (Sec. IV-B), from per-episode records.

SR: % of episodes that reach the goal. SRN: % that reach it without any collision.
CT: mean number of collision events per episode (collisions do not end an episode, so CT can
exceed 1). SPL: 100/N sum S_i p~_i / max(p_i, p~_i) with p~ the shortest path length and p the
driven length. SNT: 100/N sum S_i t_i / max(q_i, t_i) with t = shortest length / max speed and
q the navigation time.

Each summary comes with two-sided intervals (:func:`intervals`): with 100 episodes a rate near
90 % is known to some 5-7 points either way, which is what a row's gap to the paper's must be
read against.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Episode:
    """One evaluated episode. Lengths [m], times [s]. min_ped_distance: closest approach of the
    robot's surface to a pedestrian's [m] (inf without pedestrians); stuck_time: sim time spent
    nearly still (speed below the evaluation's stuck speed) away from the goal [s]."""

    index: int
    seed: int
    success: bool
    collisions: int
    path_length: float
    time: float
    shortest_length: float
    v_max: float
    subgoals: int = 0
    interventions: int = 0
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)
    goal: tuple[float, float] = (0.0, 0.0)
    reason: str = ""
    min_ped_distance: float = float("inf")
    stuck_time: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def clean(e: Episode) -> bool:
    """Whether an episode counts toward SRN: it succeeded without a collision."""
    return e.success and e.collisions == 0


def spl_term(e: Episode) -> float:
    """An episode's term of SPL (before the 100/N): p~ / max(p, p~) if it succeeded, else 0."""
    return e.shortest_length / max(e.path_length, e.shortest_length) if e.success else 0.0


def summarize(episodes: list[Episode]) -> dict[str, float]:
    """SR, SRN (%), CT (count), SPL, SNT (%) and the episode count."""
    n = len(episodes)
    if n == 0:
        raise ValueError("no episodes to summarize")
    sr = sum(e.success for e in episodes) / n
    srn = sum(clean(e) for e in episodes) / n
    ct = sum(e.collisions for e in episodes) / n
    spl = sum(spl_term(e) for e in episodes) / n
    snt = 0.0
    for e in episodes:
        if e.success:
            t = e.shortest_length / e.v_max
            snt += t / max(e.time, t)
    return {
        "SR": 100 * sr,
        "SRN": 100 * srn,
        "CT": ct,
        "SPL": 100 * spl,
        "SNT": 100 * snt / n,
        "episodes": n,
        "interventions": sum(e.interventions for e in episodes) / n,
        "subgoals": sum(e.subgoals for e in episodes) / n,
        "min_ped_distance": min((e.min_ped_distance for e in episodes), default=float("inf")),
        "stuck_time": sum(e.stuck_time for e in episodes) / n,
    }


def with_interval(m: dict[str, Any], key: str, digits: int, interval_digits: int) -> str:
    """A summary's metric, and its interval (:func:`intervals`) in brackets where the summary
    has one: ``93 (86–97)``."""
    text = f"{m[key]:.{digits}f}"
    lo_hi = m.get("intervals", {}).get(key)
    if lo_hi is None:
        return text
    lo, hi = lo_hi
    return f"{text} ({lo:.{interval_digits}f}–{hi:.{interval_digits}f})"


def rated_cells(m: dict[str, Any]) -> str:
    """The SR | SRN | CT | SPL cells of a table row, each with its interval where there is one."""
    return " | ".join(
        with_interval(m, key, digits, interval_digits)
        for key, digits, interval_digits in (
            ("SR", 0, 0),
            ("SRN", 0, 0),
            ("CT", 2, 2),
            ("SPL", 2, 1),
        )
    )


def markdown_table(rows: dict[str, dict[str, Any]]) -> str:
    """A paper-style table: one row per label."""
    out = ["| run | SR | SRN | CT | SPL | SNT | episodes |", "|---|---|---|---|---|---|---|"]
    for label, m in rows.items():
        out.append(f"| {label} | {rated_cells(m)} | {m['SNT']:.2f} | {m['episodes']} |")
    return "\n".join(out)


def intervals(
    episodes: list[Episode], level: float, resamples: int, seed: int
) -> dict[str, list[float]]:
    """Two-sided ``level`` intervals [lo, hi] of the summary's SR and SRN [%] (Wilson's score
    interval of the binomial, scipy's ``binomtest``) and of its CT and SPL (a BCa bootstrap of
    the per-episode values, ``resamples`` draws from ``seed``: the same episodes, the same
    interval). Where every episode gives the same value there is nothing to resample, and the
    interval is that value; with fewer than two episodes CT and SPL have none."""
    from scipy import stats

    n = len(episodes)
    if n == 0:
        raise ValueError("no episodes to summarize")
    out: dict[str, list[float]] = {}
    rates = {
        "SR": sum(e.success for e in episodes),
        "SRN": sum(clean(e) for e in episodes),
    }
    for key, k in rates.items():
        ci = stats.binomtest(k, n).proportion_ci(confidence_level=level, method="wilson")
        out[key] = [100.0 * float(ci.low), 100.0 * float(ci.high)]
    if n < 2:
        return out
    values = {
        "CT": np.array([e.collisions for e in episodes], np.float64),
        "SPL": 100.0 * np.array([spl_term(e) for e in episodes]),
    }
    for key, x in values.items():
        if np.all(x == x[0]):
            out[key] = [float(x[0]), float(x[0])]
            continue
        res = stats.bootstrap(
            (x,),
            np.mean,
            confidence_level=level,
            n_resamples=resamples,
            method="BCa",
            rng=np.random.default_rng(seed),
        )
        out[key] = [float(res.confidence_interval.low), float(res.confidence_interval.high)]
    return out
