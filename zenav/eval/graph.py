"""Evaluation through the launched process graph, in lockstep.

The same seeded episodes as :func:`zenav.eval.runner.evaluate`, but every stage runs as its own
process and talks over Zenoh; this process only drives the sim's episode-control queryable,
sends goals and reads the sim's truth. A seeded episode gives the same trajectory as in one
process (``tests/test_eval_graph.py``).
"""

from __future__ import annotations

import functools
import math
import queue
import tempfile
import time
from pathlib import Path

import numpy as np

from zenav import keys
from zenav.config import ROOT
from zenav.errors import ServiceError
from zenav.eval.metrics import Episode
from zenav.eval.runner import EvalConfig
from zenav.launch.graph import load_graph
from zenav.launch.runner import Launcher
from zenav.msg import (
    EpisodeReply,
    EpisodeRequest,
    Goal,
    NavStatus,
    SafetyEvent,
    SimTruth,
    decode,
    encode,
)
from zenav.planning.highlevel import load_highlevel_config
from zenav.planning.oracle import Oracle
from zenav.sim.robot import load_robot
from zenav.worlds.scenario import load_scenario

#: Wall time for in-flight messages of a stopped episode to drain, and for a goal to arrive [s].
DRAIN_S = 0.5
GOAL_REPEATS = 3


class GraphEvaluator:
    """Launches the graph once and runs episodes through it (use as a context manager).
    lowlevel_config: a file the lowlevel service reads its settings from instead of
    config/lowlevel.yaml ("": that one)."""

    def __init__(
        self,
        highlevel: str,
        lowlevel: str,
        safety: bool,
        backend: str = "fast",
        graph: str = "launch/sim.yaml",
        log_dir: str | Path | None = None,
        lidar_noise: float | None = None,
        lowlevel_config: str = "",
    ) -> None:
        g = load_graph(ROOT / graph)
        nodes = [
            n
            for n in g.nodes
            if n.service not in ("oracle", "viewer") and (safety or n.service != "safety")
        ]
        sim_args = [
            "--set",
            f"backend={backend}",
            "--set",
            "autostart=false",
            "--set",
            "mode=lockstep",
        ]
        if lidar_noise is not None:
            sim_args += ["--set", f"lidar_noise_std={lidar_noise}"]
        if not safety:
            sim_args += ["--set", "cmd_topic=cmd/raw", "--set", "cmd_msg=twist"]
        extra = {n.id: ["--set", f"policy={highlevel}"] for n in nodes if n.service == "highlevel"}
        ll_args = ["--set", f"policy={lowlevel}"]
        if lowlevel_config:  # the low level's settings from another file than the service's
            ll_args += ["--set", f"lowlevel={lowlevel_config}"]
        extra.update({n.id: ll_args for n in nodes if n.service == "lowlevel"})
        extra.update({n.id: sim_args for n in nodes if n.service == "sim"})
        self.graph = g
        self.launcher = Launcher(
            g,
            nodes,
            log_dir=log_dir or tempfile.mkdtemp(prefix="zenav-eval-"),
            console=None,
            extra_args=extra,
        )
        self.ns = g.namespace
        self._q: queue.SimpleQueue[tuple[str, bytes]] = queue.SimpleQueue()
        self._goal_id = 0

    def __enter__(self) -> GraphEvaluator:
        self.launcher.start()
        self.launcher.wait_ready()
        bus = self.launcher.bus
        assert bus is not None
        for topic in (keys.SIM_TRUTH, keys.NAV_STATUS, keys.SAFETY_EVENT):
            bus.subscribe(keys.key(self.ns, topic), functools.partial(self._on, topic))
        return self

    def __exit__(self, *exc: object) -> None:
        self.launcher.stop()

    def _on(self, topic: str, _key: str, payload: bytes) -> None:
        self._q.put((topic, payload))  # a Zenoh thread: hand over only

    def _query(self, req: EpisodeRequest) -> EpisodeReply:
        bus = self.launcher.bus
        assert bus is not None
        replies = bus.query(keys.key(self.ns, keys.SIM_EPISODE), encode(req), 30.0)
        if not replies:
            raise ServiceError("the sim did not answer its episode queryable")
        rep = decode(replies[0][1], EpisodeReply)
        if not rep.ok:
            raise ServiceError(f"the sim refused the episode: {rep.error}")
        return rep

    def run(
        self,
        scenario: str,
        oracle: Oracle,
        cfg: EvalConfig,
        index: int,
        seed: int,
        task: int | None = None,
        peds: int | None = None,
        ped_speed: float | None = None,
        wall_timeout_s: float = 600.0,
    ) -> tuple[Episode, np.ndarray]:
        """One episode; returns its record and the trajectory float[T, 2]."""
        bus = self.launcher.bus
        assert bus is not None
        self._query(EpisodeRequest(op="stop"))
        time.sleep(DRAIN_S)
        while not self._q.empty():
            self._q.get()
        # the start and goal come from the sim's own draw with this seed: peek, then send
        rep = self._query(
            EpisodeRequest(
                op="reset", scenario=scenario, task=task, seed=seed, peds=peds, ped_speed=ped_speed
            )
        )
        self._query(EpisodeRequest(op="stop"))
        self._goal_id += 1
        goal = (float(rep.goal[0]), float(rep.goal[1]))
        for _ in range(GOAL_REPEATS):
            bus.put(
                keys.key(self.ns, keys.GOAL), encode(Goal(x=goal[0], y=goal[1], id=self._goal_id))
            )
            time.sleep(DRAIN_S / GOAL_REPEATS)
        time.sleep(DRAIN_S)
        while not self._q.empty():
            self._q.get()
        rep = self._query(
            EpisodeRequest(
                op="reset", scenario=scenario, task=task, seed=seed, peds=peds, ped_speed=ped_speed
            )
        )
        sc = load_scenario(scenario)
        start = rep.start
        sp = oracle.shortest(sc, (float(start[0]), float(start[1])), goal)
        shortest = (
            sp.length if sp.reachable else float(np.hypot(goal[0] - start[0], goal[1] - start[1]))
        )
        vmax = load_robot("sim").v_max
        limit = max(cfg.min_time_s, cfg.time_limit_factor * shortest / vmax)
        poses: dict[int, tuple[float, float]] = {}
        gaps: dict[int, float] = {}
        rb = load_robot("sim")
        ped_r = sc.pedestrians.radius
        collisions, interventions, state, t_sim, subgoals = 0, 0, "navigating", 0.0, 0
        deadline = time.monotonic() + wall_timeout_s
        ended_at: int | None = None  # the tick the planner ended the episode on
        counted: dict[int, int] = {}  # collisions so far, by tick
        while time.monotonic() < deadline:
            if ended_at is not None and ended_at in poses:
                break  # the sim's truth of the last tick is in too (it may come after the end)
            try:
                topic, payload = self._q.get(timeout=1.0)
            except queue.Empty:
                if ended_at is not None:
                    break
                continue
            if topic == keys.SIM_TRUTH:
                tr = decode(payload, SimTruth)
                if tr.episode != rep.episode:
                    continue
                poses[tr.seq] = (tr.x, tr.y)
                if len(tr.pedestrians):
                    p = tr.pedestrians
                    gaps[tr.seq] = float(
                        np.hypot(p[:, 0] - tr.x, p[:, 1] - tr.y).min() - rb.radius - ped_r
                    )
                counted[tr.seq] = tr.collisions
                if ended_at is not None:
                    continue  # truth of ticks up to the end, nothing else counts now
                t_sim = tr.stamp
                if t_sim > limit:
                    state = "failed"
                    break
            elif ended_at is not None:
                continue
            elif topic == keys.SAFETY_EVENT:
                interventions = max(interventions, decode(payload, SafetyEvent).count)
            else:
                st = decode(payload, NavStatus)
                if st.goal_id == self._goal_id:
                    subgoals = max(subgoals, st.subgoals)
                if st.goal_id == self._goal_id and st.state in ("reached", "failed"):
                    state = st.state
                    t_sim = st.stamp
                    ended_at = st.seq
        self._query(EpisodeRequest(op="stop"))
        traj = np.array([poses[k] for k in sorted(poses) if k <= round(t_sim / rep.dt)]).reshape(
            -1, 2
        )
        steps = np.linalg.norm(np.diff(traj, axis=0), axis=1) if len(traj) > 1 else np.zeros(0)
        length = float(steps.sum())
        away = (
            np.hypot(traj[1:, 0] - goal[0], traj[1:, 1] - goal[1])
            > load_highlevel_config().goal_tolerance
        )
        stuck = float(((steps / rep.dt < cfg.stuck_speed) & away).sum() * rep.dt)
        last = round(t_sim / rep.dt)
        collisions = max((c for k, c in counted.items() if k <= last), default=0)
        min_gap = min((g for k, g in gaps.items() if k <= last), default=math.inf)
        ep = Episode(
            index=index,
            seed=seed,
            success=state == "reached",
            collisions=int(collisions),
            path_length=length,
            time=float(t_sim),
            shortest_length=float(shortest),
            v_max=vmax,
            interventions=int(interventions),
            start=(float(start[0]), float(start[1]), float(start[2])),
            goal=goal,
            reason="reached" if state == "reached" else "time limit",
            min_ped_distance=min_gap,
            stuck_time=stuck,
            subgoals=subgoals,
        )
        return ep, traj
