"""``zenav demo``: launch the navigation graph in real time, send a goal, watch it get there.

Writes ``DIR/trajectory.png`` (map, driven path, sub-goals, pedestrians' tracks) and
``DIR/result.json`` (reached, time, path length, collisions, sub-goals), then stops the graph.
"""

from __future__ import annotations

import functools
import json
import queue
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from zenav import keys
from zenav.config import ROOT, load
from zenav.errors import ServiceError
from zenav.launch.graph import Graph, load_graph, node_config
from zenav.launch.runner import Launcher
from zenav.msg import (
    EpisodeReply,
    EpisodeRequest,
    Goal,
    NavStatus,
    SimTruth,
    Subgoal,
    decode,
    encode,
)


@dataclass(frozen=True)
class DemoConfig:
    """graph: the launch file. scenario, task, seed: the default run. backend: sim backend.
    speedup: real-time factor. max_wall_s: give up after this much wall time [s].
    goal_repeat_s: re-send the goal until the planner acknowledges it [s].
    progress_every_s: console progress period [s]. gif_frames, gif_fps: the animation keeps at
    most this many frames, played at this rate."""

    graph: str = "launch/sim.yaml"
    scenario: str = "home1"
    task: int = 0
    seed: int = 0
    backend: str = "pybullet"
    speedup: float = 1.0
    max_wall_s: float = 240.0
    goal_repeat_s: float = 1.0
    progress_every_s: float = 1.0
    gif_frames: int = 120
    gif_fps: int = 10

    def __post_init__(self) -> None:
        if not self.speedup > 0.0:
            raise ValueError(f"demo: speedup must be positive, not {self.speedup}")


def load_demo_config(path: str = "config/demo.yaml") -> DemoConfig:
    return load(DemoConfig, ROOT / path)


def node_args(graph: Graph, cfg: DemoConfig) -> dict[str, list[str]]:
    """The demo's settings for the graph's nodes: the sim runs ``cfg``'s episode, and every
    service runs in real time, the planners' put-off scaled to the sim's speed-up."""
    sim_args = [
        "--set",
        "mode=realtime",
        "--set",
        f"scenario={cfg.scenario}",
        "--set",
        f"seed={cfg.seed}",
        "--set",
        f"task={cfg.task}",
        "--set",
        f"backend={cfg.backend}",
        "--set",
        f"speedup={cfg.speedup}",
    ]
    realtime = ["--set", "mode=realtime"]
    extra = {
        "sim": sim_args,
        **{n: realtime for n in ("perception", "highlevel", "lowlevel", "safety")},
    }
    for node in graph.nodes:
        if node.id in ("perception", "highlevel"):
            # the planners' put-off is wall time: a tick of a sped-up sim is that much shorter
            defer = node_config(node)[1].realtime_defer_s / cfg.speedup
            extra[node.id] = [*realtime, "--set", f"realtime_defer_s={defer}"]
    return extra


def run_demo(
    cfg: DemoConfig, out: Path, headless: bool = True, console: Any = sys.stdout, gif: bool = False
) -> dict[str, Any]:
    """Run one demo episode through the launched graph; return the result dict."""
    out.mkdir(parents=True, exist_ok=True)
    graph = load_graph(ROOT / cfg.graph if not Path(cfg.graph).is_absolute() else cfg.graph)
    ns = graph.namespace
    extra = node_args(graph, cfg)
    launcher = Launcher(
        graph,
        log_dir=out / "logs",
        console=None,
        extra_args={k: v for k, v in extra.items() if any(n.id == k for n in graph.nodes)},
    )
    events: queue.SimpleQueue[tuple[str, bytes]] = queue.SimpleQueue()
    result: dict[str, Any] = {
        "scenario": cfg.scenario,
        "task": cfg.task,
        "seed": cfg.seed,
        "reached": False,
    }
    try:
        launcher.start()
        console.write(f"[demo] starting graph {graph.name} ({len(graph.nodes)} services)...\n")
        launcher.wait_ready()
        bus = launcher.bus
        assert bus is not None
        for topic in (keys.SIM_TRUTH, keys.SUBGOAL, keys.NAV_STATUS):
            bus.subscribe(keys.key(ns, topic), functools.partial(_hand_over, events, topic))
        replies = bus.query(
            keys.key(ns, keys.SIM_EPISODE),
            encode(EpisodeRequest(op="reset", scenario=cfg.scenario, task=cfg.task, seed=cfg.seed)),
            30.0,
        )
        if not replies:
            raise ServiceError("the sim did not answer the episode reset")
        rep = decode(replies[0][1], EpisodeReply)
        if not rep.ok:
            raise ServiceError(f"episode reset refused: {rep.error}")
        goal = (float(rep.goal[0]), float(rep.goal[1]))
        console.write(
            f"[demo] {cfg.scenario}: start ({rep.start[0]:.2f}, {rep.start[1]:.2f}), goal ({goal[0]:.2f}, {goal[1]:.2f})\n"
        )
        poses: list[tuple[float, float]] = []
        peds: list[np.ndarray] = []
        subgoals: list[tuple[float, float]] = []
        collisions = 0
        status: NavStatus | None = None
        t0 = time.monotonic()
        last_goal = last_print = 0.0
        sim_t0: float | None = None
        sim_t = 0.0
        acked = False
        while time.monotonic() - t0 < cfg.max_wall_s:
            now = time.monotonic()
            if not acked and now - last_goal >= cfg.goal_repeat_s:
                bus.put(keys.key(ns, keys.GOAL), encode(Goal(x=goal[0], y=goal[1], id=1)))
                last_goal = now
            try:
                topic, payload = events.get(timeout=0.1)
            except queue.Empty:
                continue
            if topic == keys.SIM_TRUTH:
                tr = decode(payload, SimTruth)
                if tr.episode != rep.episode:
                    continue
                poses.append((tr.x, tr.y))
                peds.append(tr.pedestrians)
                collisions = tr.collisions
                sim_t = tr.stamp
            elif topic == keys.SUBGOAL:
                sg = decode(payload, Subgoal)
                if (
                    sg.active
                    and sg.reason not in ("hold",)
                    and (not subgoals or subgoals[-1] != (sg.x, sg.y))
                ):
                    subgoals.append((sg.x, sg.y))
            else:
                status = decode(payload, NavStatus)
                if status.goal_id == 1 and status.state != "idle":
                    acked = True
                    if sim_t0 is None:
                        sim_t0 = status.stamp
                if acked and status.state in ("reached", "failed"):
                    break
            if now - last_print >= cfg.progress_every_s and status is not None:
                console.write(
                    f"[demo] t={sim_t:6.1f} s  {status.state:<10} distance {status.distance:5.2f} m  sub-goals {len(subgoals)}  collisions {collisions}\n"
                )
                console.flush()
                last_print = now
        reached = status is not None and status.state == "reached" and status.goal_id == 1
        length = (
            float(np.linalg.norm(np.diff(np.array(poses), axis=0), axis=1).sum())
            if len(poses) > 1
            else 0.0
        )
        result.update(
            reached=bool(reached),
            state=status.state if status else "no status",
            time=float(sim_t - (sim_t0 or 0.0)),
            wall_time=time.monotonic() - t0,
            path_length=length,
            collisions=int(collisions),
            subgoals=len(subgoals),
            start=[float(v) for v in rep.start],
            goal=list(goal),
        )
        draw_run(
            cfg.scenario,
            np.array(poses).reshape(-1, 2),
            np.array(subgoals).reshape(-1, 2),
            peds,
            goal,
            out / "trajectory.png",
            title=f"{cfg.scenario}: {'reached' if reached else result['state']} in {result['time']:.1f} s",
        )
        if gif:
            animate_run(
                cfg.scenario,
                np.array(poses).reshape(-1, 2),
                peds,
                goal,
                out / "trajectory.gif",
                cfg.gif_frames,
                cfg.gif_fps,
            )
            console.write(f"[demo] wrote {out / 'trajectory.gif'}\n")
        console.write(
            f"[demo] {'reached the goal' if reached else 'did not reach the goal'}: {result['time']:.1f} s, {length:.1f} m, {collisions} collisions, {len(subgoals)} sub-goals\n"
        )
    finally:
        launcher.stop()
    tmp = out / "result.json.tmp"
    tmp.write_text(json.dumps(result, indent=2))
    tmp.replace(out / "result.json")
    console.write(f"[demo] wrote {out / 'trajectory.png'} and {out / 'result.json'}\n")
    return result


def _hand_over(
    q: queue.SimpleQueue[tuple[str, bytes]], topic: str, _key: str, payload: bytes
) -> None:
    q.put((topic, payload))  # on a Zenoh thread: hand over, never block


def draw_run(
    scenario: str,
    poses: np.ndarray,
    subgoals: np.ndarray,
    peds: list[np.ndarray],
    goal: tuple[float, float],
    path: Path,
    title: str = "",
) -> None:
    """The map, the driven path, sub-goals and pedestrian tracks coloured by time."""
    import matplotlib.pyplot as plt

    from zenav.worlds.draw import draw_scenario
    from zenav.worlds.scenario import load_scenario

    ax = draw_scenario(load_scenario(scenario), tasks=False)
    if peds and len(peds[0]):
        n = min(len(p) for p in peds)
        track = np.array([p[:n] for p in peds])
        tt = np.linspace(0, 1, len(track))
        for j in range(n):
            ax.scatter(track[:, j, 0], track[:, j, 1], c=tt, cmap="viridis", s=2, alpha=0.6)
    if len(poses):
        ax.plot(poses[:, 0], poses[:, 1], "-", color="tab:red", lw=2, label="robot")
        ax.plot(*poses[0], "o", color="tab:red")
    if len(subgoals):
        ax.plot(subgoals[:, 0], subgoals[:, 1], "x", color="tab:blue", ms=8, label="sub-goals")
    ax.plot(*goal, "*", color="gold", mec="k", ms=16, label="goal")
    ax.legend(loc="upper right", fontsize=8)
    if title:
        ax.set_title(title)
    ax.figure.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(ax.figure)


def animate_run(
    scenario: str,
    poses: np.ndarray,
    peds: list[np.ndarray],
    goal: tuple[float, float],
    path: Path,
    max_frames: int,
    fps: int,
) -> None:
    """An animated GIF of the run: the robot's path growing, pedestrians moving."""
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    from zenav.worlds.draw import draw_scenario
    from zenav.worlds.scenario import load_scenario

    ax = draw_scenario(load_scenario(scenario), tasks=False)
    ax.plot(*goal, "*", color="gold", mec="k", ms=16)
    n = len(poses)
    idx = np.unique(np.linspace(0, max(n - 1, 0), min(max_frames, max(n, 1))).astype(int))
    (line,) = ax.plot([], [], "-", color="tab:red", lw=2)
    (dot,) = ax.plot([], [], "o", color="tab:red", ms=8)
    crowd = ax.scatter([], [], s=60, color="tab:purple", alpha=0.6)

    def frame(k: int) -> tuple[Any, ...]:
        line.set_data(poses[: k + 1, 0], poses[: k + 1, 1])
        dot.set_data(poses[k : k + 1, 0], poses[k : k + 1, 1])
        if peds and k < len(peds) and len(peds[k]):
            crowd.set_offsets(np.asarray(peds[k])[:, :2])
        return line, dot, crowd

    FuncAnimation(ax.figure, frame, frames=idx, blit=True).save(
        path, writer=PillowWriter(fps=fps), dpi=70
    )
    plt.close(ax.figure)
