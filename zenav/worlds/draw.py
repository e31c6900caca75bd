"""Pictures of scenarios and runs (matplotlib, headless)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Circle, Polygon, Rectangle

from zenav.worlds.scenario import Scenario, wall_rects

WALL_COLOR = "#333333"
FURNITURE_COLOR = "#a0784a"


def draw_scenario(sc: Scenario, ax: Any = None, tasks: bool = True, routes: bool = True) -> Any:
    """Draw walls, furniture, tasks (start arrow, goal star, sampling regions) and routes."""
    if ax is None:
        _, ax = plt.subplots(
            figsize=(8, 8 * (sc.bounds[3] - sc.bounds[1]) / max(sc.bounds[2] - sc.bounds[0], 1e-9))
        )
    geo = sc.geometry()
    nw = len(wall_rects(sc))
    for i, quad in enumerate(geo.quads):
        ax.add_patch(
            Polygon(quad, closed=True, color=WALL_COLOR if i < nw else FURNITURE_COLOR, lw=0)
        )
    for c in sc.cylinders:
        ax.add_patch(Circle(c.center, c.radius, color=FURNITURE_COLOR, lw=0))
    if tasks:
        for i, t in enumerate(sc.tasks):
            color = plt.cm.tab10(i % 10)
            if t.start_region is not None:
                r = t.start_region
                ax.add_patch(
                    Rectangle(r[:2], r[2] - r[0], r[3] - r[1], fill=False, ls="--", ec=color, lw=1)
                )
            if t.goal_region is not None:
                r = t.goal_region
                ax.add_patch(
                    Rectangle(r[:2], r[2] - r[0], r[3] - r[1], fill=False, ls=":", ec=color, lw=1.5)
                )
            if t.start is not None:
                x, y, yaw = t.start
                ax.annotate(
                    "",
                    (x + 0.5 * np.cos(yaw), y + 0.5 * np.sin(yaw)),
                    (x, y),
                    arrowprops=dict(arrowstyle="->", color=color, lw=2),
                )
                ax.plot(x, y, "o", color=color)
                ax.text(x, y - 0.4, f"S{i}", color=color, ha="center", fontsize=8)
            if t.goal is not None:
                ax.plot(*t.goal, "*", color=color, ms=14)
                ax.text(t.goal[0], t.goal[1] + 0.3, f"G{i}", color=color, ha="center", fontsize=8)
    if routes:
        for route in sc.pedestrians.routes:
            a = np.array(route)
            ax.plot(a[:, 0], a[:, 1], "--", color="tab:purple", lw=1)
    ax.set_xlim(sc.bounds[0] - 0.3, sc.bounds[2] + 0.3)
    ax.set_ylim(sc.bounds[1] - 0.3, sc.bounds[3] + 0.3)
    ax.set_aspect("equal")
    p = sc.pedestrians
    extra = f", {p.count} pedestrians ({p.mode}, {p.speed} m/s)" if p.count else ""
    ax.set_title(f"{sc.name}{extra}")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    return ax


def save_scenario_png(sc: Scenario, out: str | Path, pedestrians: np.ndarray | None = None) -> Path:
    """Draw ``sc`` (and optional pedestrian positions float[P, >=2]) to a PNG file."""
    ax = draw_scenario(sc)
    if pedestrians is not None and len(pedestrians):
        for q in pedestrians:
            ax.add_patch(Circle(q[:2], sc.pedestrians.radius, color="tab:purple", alpha=0.5))
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    ax.figure.savefig(out, dpi=110, bbox_inches="tight")
    plt.close(ax.figure)
    return out
