"""The paper's navigation metrics (Sec. IV-B), from per-episode records.

SR: % of episodes that reach the goal. SRN: % that reach it without any collision.
CT: mean number of collision events per episode (collisions do not end an episode, so CT can
exceed 1). SPL: 100/N sum S_i p~_i / max(p_i, p~_i) with p~ the shortest path length and p the
driven length. SNT: 100/N sum S_i t_i / max(q_i, t_i) with t = shortest length / max speed and
q the navigation time.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any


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


def summarize(episodes: list[Episode]) -> dict[str, float]:
    """SR, SRN (%), CT (count), SPL, SNT (%) and the episode count."""
    n = len(episodes)
    if n == 0:
        raise ValueError("no episodes to summarize")
    sr = sum(e.success for e in episodes) / n
    srn = sum(e.success and e.collisions == 0 for e in episodes) / n
    ct = sum(e.collisions for e in episodes) / n
    spl = (
        sum(
            e.shortest_length / max(e.path_length, e.shortest_length) for e in episodes if e.success
        )
        / n
    )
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


def markdown_table(rows: dict[str, dict[str, float]]) -> str:
    """A paper-style table: one row per label."""
    out = ["| run | SR | SRN | CT | SPL | SNT | episodes |", "|---|---|---|---|---|---|---|"]
    for label, m in rows.items():
        out.append(
            f"| {label} | {m['SR']:.0f} | {m['SRN']:.0f} | {m['CT']:.2f} | {m['SPL']:.2f} | {m['SNT']:.2f} | {m['episodes']} |"
        )
    return "\n".join(out)
