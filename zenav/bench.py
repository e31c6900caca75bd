"""``zenav bench``: measurements on the real code paths, written to docs/benchmarks.md.

Each benchmark returns a JSON-able dict and a markdown section; sections are replaced in place
in docs/benchmarks.md between ``<!-- bench:NAME -->`` markers, so benchmarks run separately
keep each other's results. Every figure is reported with min / median / p99 where it is a
distribution, with the machine, the date and the commit.
"""

from __future__ import annotations

import contextlib
import datetime as dt
import functools
import gc
import json
import math
import os
import platform
import re
import shutil
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from zenav.config import ROOT, git_commit, load
from zenav.trace import TRACE_ENV, read_traces, timeline, timeline_table

BENCH_MD = ROOT / "docs" / "benchmarks.md"


@dataclass(frozen=True)
class SimBenchConfig:
    """scenario: world to measure; scans: timed scans per backend; warmup: untimed calls;
    single_steps: timed single-env steps; batch_envs: envs of the batched backend;
    batch_steps: timed batched steps; seed."""

    scenario: str = "restaurant"
    scans: int = 200
    warmup: int = 20
    single_steps: int = 500
    batch_envs: int = 64
    batch_steps: int = 100
    seed: int = 0


def machine() -> dict[str, Any]:
    """Where and when a benchmark ran."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "date": dt.datetime.now().strftime("%Y-%m-%d %H:%M"),
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "commit": git_commit("uncommitted"),
    }


def stats(samples_ms: list[float] | np.ndarray) -> dict[str, float]:
    a = np.asarray(samples_ms, dtype=np.float64)
    return {
        "min": float(a.min()),
        "median": float(np.median(a)),
        "p99": float(np.percentile(a, 99)),
        "mean": float(a.mean()),
        "n": int(a.size),
    }


def timed(
    fn: Callable[[], Any],
    n: int,
    warmup: int,
    period: float = 0.0,
    before: Callable[[], Any] | None = None,
) -> list[float]:
    """Milliseconds per call of ``fn``; back to back, or one call every ``period`` seconds
    (as a service called at the sensor rate runs it: waking, with cold caches); ``before``,
    untimed, ahead of every call."""
    for _ in range(warmup):
        if before is not None:
            before()
        fn()
    out = []
    for _ in range(n):
        if period:
            time.sleep(period)
        if before is not None:
            before()
        t = time.perf_counter()
        fn()
        out.append((time.perf_counter() - t) * 1e3)
    return out


def bench_sim(cfg: SimBenchConfig | None = None) -> tuple[dict[str, Any], str]:
    """Per-scan cost of both backends and single/batched env-steps/s on one scenario."""
    import numba

    from zenav.sim.batch import BatchWorld
    from zenav.sim.world import load_sim_config, make_world
    from zenav.worlds.scenario import load_scenario

    cfg = cfg or load(SimBenchConfig, ROOT / "config/bench/sim.yaml")
    sc = load_scenario(cfg.scenario)
    scfg = load_sim_config()
    worlds = {b: make_world(b, sc, scfg) for b in ("pybullet", "fast")}
    rng = np.random.default_rng(cfg.seed)
    for w in worlds.values():
        w.reset(cfg.seed)
    # the same poses for both backends: a random walk of the robot through the scene
    res: dict[str, Any] = {
        "scenario": cfg.scenario,
        "pedestrians": sc.pedestrians.count,
        "segments": len(sc.geometry().segments),
        "beams": worlds["fast"].robot.lidar_beams,
    }
    scan_ms = {}
    scan_stats = {}
    for name, w in worlds.items():
        w.reset(cfg.seed)
        samples = timed(w.scan, cfg.scans, cfg.warmup)
        scan_stats[name] = stats(samples)
        scan_ms[name] = scan_stats[name]["median"]
    res["scan_ms"] = scan_ms
    res["scan_ms_stats"] = scan_stats
    res["scan_ratio"] = scan_ms["pybullet"] / scan_ms["fast"]
    cmds = rng.uniform([0.0, -1.0], [0.8, 1.0], size=(cfg.single_steps, 2))
    single = {}
    for name, w in worlds.items():
        w.reset(cfg.seed)
        n = cfg.single_steps if name == "fast" else max(cfg.single_steps // 5, 10)
        t = time.perf_counter()
        for k in range(n):
            w.step(*cmds[k])
            w.scan()
        single[name] = n / (time.perf_counter() - t)
    b = BatchWorld(cfg.batch_envs, scfg)
    for e in range(cfg.batch_envs):
        b.set_scenario(e, sc)
        b.reset(e, cfg.seed + e)
    bc = rng.uniform([0.0, -1.0], [0.8, 1.0], size=(cfg.batch_envs, 2))
    for _ in range(5):
        b.step(bc)
        b.scans()
    t = time.perf_counter()
    for _ in range(cfg.batch_steps):
        b.step(bc)
        b.scans()
    batched = cfg.batch_envs * cfg.batch_steps / (time.perf_counter() - t)
    res["steps_per_s"] = {
        "single": single["fast"],
        "single_pybullet": single["pybullet"],
        "batched": batched,
    }
    res["batch_envs"] = cfg.batch_envs
    res["numba_threads"] = numba.get_num_threads()
    for w in worlds.values():
        w.close()
    s = scan_stats
    md = "\n".join(
        [
            f"Scenario `{cfg.scenario}`: {res['segments']} wall/furniture segments, {len(sc.cylinders)} cylinders, "
            f"{res['pedestrians']} pedestrians, {res['beams']} beams. Command: `zenav bench sim`.",
            "",
            "| measure | PyBullet `rayTestBatch` | fast (numba) | ratio |",
            "|---|---|---|---|",
            f"| ms per scan, min / median / p99 | {s['pybullet']['min']:.3f} / {s['pybullet']['median']:.3f} / {s['pybullet']['p99']:.3f} "
            f"| {s['fast']['min']:.4f} / {s['fast']['median']:.4f} / {s['fast']['p99']:.4f} | **{res['scan_ratio']:.0f}x** (target >= 20x) |",
            f"| single-env steps/s (step + scan) | {single['pybullet']:.0f} | {single['fast']:.0f} | {single['fast'] / single['pybullet']:.0f}x |",
            f"| batched env-steps/s ({cfg.batch_envs} envs, {res['numba_threads']} threads, pedestrians + lidar) | - | **{batched:.0f}** (target >= 10000) | |",
        ]
    )
    return res, md


@dataclass(frozen=True)
class SafetyBenchConfig:
    """scenario: static world; robot_xy: where the robot stands [m]; pedestrians: crowd size;
    crowd_inner, crowd_radius: the crowd walks between these distances [m]; speed: walking
    speed range [m/s]; steps: timed scans; warmup: untimed ones; command: (v, w); seed;
    passes: how many times the scans run through a fresh filter."""

    scenario: str = "site30"
    robot_xy: tuple[float, float] = (15.0, 15.0)
    pedestrians: int = 23
    crowd_inner: float = 1.0
    crowd_radius: float = 5.5
    speed: tuple[float, float] = (0.5, 1.2)
    steps: int = 300
    warmup: int = 20
    command: tuple[float, float] = (0.6, 0.2)
    seed: int = 0
    passes: int = 5

    def validate(self) -> None:
        if self.passes < 1 or self.steps < 1:
            raise ValueError(
                f"passes and steps must be at least 1, not {self.passes} and {self.steps}"
            )


def bench_safety(cfg: SafetyBenchConfig | None = None) -> tuple[dict[str, Any], str]:
    """Filter latency per scan (tracking + zones) against the pure forward simulation of the
    same command in the same run. A crowd of ``pedestrians`` walks in straight lines (bouncing
    to stay within ``crowd_radius``) around a robot standing in the scenario, rendered by the
    fast ray caster, so every one of them is in view and tracked. Each scan's two halves are
    timed too, as the service runs them: the scan's (tracking, when scan and odometry arrive)
    and the command's (zones, scale search, evade: on the command's way to the wheels). The
    scans are rendered first, then run ``passes`` times through a fresh filter; a scan's time
    is its median over the passes."""
    from zenav.perception.core import adapt_scan, load_perception_config
    from zenav.safety.core import SafetyFilter, load_safety_config
    from zenav.sim.robot import load_robot
    from zenav.sim.world import cast_lidar
    from zenav.worlds.scenario import load_scenario

    cfg = cfg or load(SafetyBenchConfig, ROOT / "config/bench/safety.yaml")
    sc = load_scenario(cfg.scenario)
    g = sc.geometry()
    rb = load_robot("sim")
    pcfg = load_perception_config()
    rng = np.random.default_rng(cfg.seed)
    robot = np.array([*cfg.robot_xy, 0.0])
    ang0 = rng.uniform(-np.pi, np.pi, cfg.pedestrians)
    rad0 = rng.uniform(cfg.crowd_inner, cfg.crowd_radius, cfg.pedestrians)
    peds = robot[:2] + np.stack([rad0 * np.cos(ang0), rad0 * np.sin(ang0)], axis=1)
    heading = rng.uniform(-np.pi, np.pi, cfg.pedestrians)
    speed = rng.uniform(*cfg.speed, cfg.pedestrians)
    vel = np.stack([speed * np.cos(heading), speed * np.sin(heading)], axis=1)
    ang = pcfg.angles()
    v, om = cfg.command
    dt = 0.1
    scans = []
    for _ in range(cfg.steps + cfg.warmup):
        peds = peds + vel * dt
        rel = peds - robot[:2]
        d = np.hypot(rel[:, 0], rel[:, 1])
        bounce = (d > cfg.crowd_radius) | (d < cfg.crowd_inner)
        vel[bounce] *= -1
        out = cast_lidar(rb, g, robot, peds, sc.pedestrians.radius)
        r, _ = adapt_scan(
            out,
            rb.lidar_angle_min,
            rb.lidar_increment,
            rb.lidar_range_min,
            rb.lidar_range_max,
            pcfg,
        )
        scans.append(r)
    pose = (float(robot[0]), float(robot[1]), float(robot[2]))
    # times [pass, scan, part]: whole, scan's half, command's half, forward simulation
    times = np.zeros((cfg.passes, cfg.steps, 4))
    tracks, evaded = [], []
    # as the service runs it (zenav/node.py): what was built before the loop (modules, the
    # sim's numba kernels) out of the collector's sight, so a full collection on a timed
    # scan walks only what the scans left behind
    gc.collect()
    gc.freeze()
    try:
        for p in range(cfg.passes):  # the same scans through a fresh filter: the same verdicts
            f = SafetyFilter(load_safety_config())
            for k, r in enumerate(scans):
                t = k * dt
                t0 = time.perf_counter()
                static, moving = f.observe(r, ang, pose, t)
                tm = time.perf_counter()
                verdict = f.filter(v, om, pose, static, moving)
                t1 = time.perf_counter()
                f.ttc(pose, v, om, static, moving)
                t2 = time.perf_counter()
                if k >= cfg.warmup:
                    times[p, k - cfg.warmup] = (t1 - t0, tm - t0, t1 - tm, t2 - t1)
                    if p == 0:
                        tracks.append(len(f.tracker.tracks))
                        evaded.append(verdict.kind == "evade")
    finally:
        gc.unfreeze()
    # each scan's time: its median over the passes, which a stray pre-emption of this shared
    # machine's process does not move; each pass's own p99 is reported beside it
    per_scan = np.median(times, axis=0) * 1e3
    sf, s_scan, s_cmd, sb = (stats(per_scan[:, i]) for i in range(4))
    pass_p99 = np.percentile(times[:, :, 0] * 1e3, 99, axis=1)
    res = {
        "safety_ms": {"filter": sf, "scan_half": s_scan, "command_half": s_cmd, "forward_sim": sb},
        "safety_ratio": sf["median"] / sb["median"],
        # the tail against the same run's baseline: a slow spell of the machine moves both
        "safety_p99_ratio": sf["p99"] / sb["median"],
        "tracks_mean": float(np.mean(tracks)),
        "evading_scans": int(np.sum(evaded)),
        "pedestrians": cfg.pedestrians,
        "passes": cfg.passes,
        "pass_p99_ms": [float(x) for x in pass_p99],
    }
    md = "\n".join(
        [
            f"{cfg.pedestrians} pedestrians walking within {cfg.crowd_radius} m of a robot in `{cfg.scenario}`, 1080 beams, {cfg.steps} scans; "
            f"{res['tracks_mean']:.1f} tracks on average (some pedestrians hide others); the filter evades on {res['evading_scans']} of the scans. "
            "The service runs each scan's two halves at different times: the scan's when scan and odometry arrive (while the low level computes), "
            "the command's when the command does (only it lies between the low level and the wheels). "
            f"The scans run {cfg.passes} times through a fresh filter (the same verdicts each time); a scan's time is its median over the passes. Command: `zenav bench safety`.",
            "",
            "| per scan | min | median | p99 |",
            "|---|---|---|---|",
            f"| whole filter (clustering, free-space test, tracking, zones, scale search, evade) [ms] | {sf['min']:.3f} | {sf['median']:.3f} | **{sf['p99']:.3f}** (target <= 1 ms) |",
            f"| the scan's half (returns, free-space test, tracking) [ms] | {s_scan['min']:.3f} | {s_scan['median']:.3f} | {s_scan['p99']:.3f} |",
            f"| the command's half (zones, scale search, evade) [ms] | {s_cmd['min']:.3f} | {s_cmd['median']:.3f} | {s_cmd['p99']:.3f} |",
            f"| forward simulation of the command alone [ms] | {sb['min']:.4f} | {sb['median']:.4f} | {sb['p99']:.4f} |",
            f"| ratio filter / forward simulation (median; the filter's p99 over the simulation's median) | | {res['safety_ratio']:.0f}x | {res['safety_p99_ratio']:.0f}x |",
            f"| whole filter, each pass alone: p99 of its {cfg.steps} scans [ms] | {pass_p99.min():.3f} | {np.median(pass_p99):.3f} | max {pass_p99.max():.3f} |",
        ]
    )
    return res, md


@dataclass(frozen=True)
class LatencyBenchConfig:
    """scenario: world whose scans are replayed; graph: the launch file (its perception,
    highlevel, lowlevel and safety nodes are started; this process plays the sim); ticks: timed
    ticks; warmup: untimed ones; rate_hz: publishing rate (the lidar's); goal_ahead: the goal
    sits this far ahead of the start [m]; seed. split_robot, split_laptop: the two halves of
    ``zenav bench split``. composed: the same graph with nodes composed in one process, timed
    after it in the same run (empty: not timed). mode: the four services' mode in the timed
    graphs: realtime, as a robot runs them (the demo, launch/robot.yaml and laptop.yaml: the
    command acts on the newest sub-goal and scan, perception and the high level start on a
    tick once the control path has had the cores), or lockstep, as evaluation
    does (every tick waits for its own sub-goal). compare_lockstep: with realtime, also time
    the lockstep graph end to end in the same run."""

    scenario: str = "restaurant"
    graph: str = "launch/sim.yaml"
    ticks: int = 300
    warmup: int = 30
    rate_hz: float = 10.0
    goal_ahead: float = 8.0
    seed: int = 0
    split_robot: str = "launch/robot.yaml"
    split_laptop: str = "launch/laptop.yaml"
    composed: str = "launch/sim_composed.yaml"
    mode: Literal["realtime", "lockstep"] = "realtime"
    compare_lockstep: bool = True


def _proc_stats(pid: int) -> tuple[float, float]:
    """(CPU seconds used, resident memory MB) of a process, from /proc."""
    with open(f"/proc/{pid}/stat") as f:
        parts = f.read().rsplit(")", 1)[1].split()
    cpu = (int(parts[11]) + int(parts[12])) / os.sysconf("SC_CLK_TCK")
    rss = 0.0
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                rss = int(line.split()[1]) / 1024
    return cpu, rss


#: The echo peer of :func:`zenoh_hop_floor`: returns every sample on ``ping`` as ``pong``.
_ECHO = """
import sys, time, zenoh
from zenav.bus.zenoh_bus import zenoh_config
s = zenoh.open(zenoh_config(sys.argv[1], connect=[sys.argv[2]]))
pub = s.declare_publisher("zenav/bench/pong")
sub = s.declare_subscriber("zenav/bench/ping", lambda m: pub.put(m.payload.to_bytes()))
sys.stdout.write("ready\\n"); sys.stdout.flush()
sys.stdin.read()
sub.undeclare()
s.close()
"""


def zenoh_hop_floor(
    zenoh_cfg: str, n: int, period: float, size: int, service: bool = False
) -> tuple[list[float], float]:
    """Half the round trip of ``size`` bytes to an echo process and back over Zenoh on loopback,
    at the given period [ms per hop]: what one hop costs before any service code runs; with
    ``service``, a scan of ``size`` bytes of ranges through the echo service
    (:mod:`zenav.bench_echo`): what one hop costs through the service runtime. Also returns the
    echo process's CPU time per round trip [ms] (one message in, one out: Zenoh's threads and
    the interpreter's together), from /proc at the clock tick's resolution."""
    import sys
    import threading

    from zenav import keys
    from zenav.bus.zenoh_bus import ZenohBus, zenoh_config
    from zenav.launch.runner import free_port
    from zenav.msg import Scan, encode

    ep = f"tcp/127.0.0.1:{free_port()}"
    back = threading.Event()
    out: list[float] = []
    if service:
        from zenav.bench_echo import EchoConfig

        echo_cfg = "config/bench/echo.yaml"  # the echo service's topics, read by both ends
        topics = load(EchoConfig, ROOT / echo_cfg)
        ping, pong = (keys.key(keys.DEFAULT_NS, t) for t in (topics.ping, topics.pong))
        cmd = ["-m", "zenav.bench_echo", "--config", echo_cfg]
        cmd += ["--zenoh", zenoh_cfg, "--connect", ep, "--log-level", "WARNING"]
        beams = size // 4
        scan = Scan(
            ranges=np.full(beams, 3.0, np.float32),
            angle_min=-math.pi,
            angle_increment=2 * math.pi / beams,
            range_min=0.3,
            range_max=6.0,
            stamp=0.0,
            seq=0,
        )
        payload = encode(scan)
    else:
        ping, pong = "zenav/bench/ping", "zenav/bench/pong"
        cmd = ["-c", _ECHO, zenoh_cfg, ep]
        payload = bytes(size)
    with ZenohBus(zenoh_config(zenoh_cfg, listen=[ep])) as bus:
        bus.subscribe(pong, lambda _k, _p: back.set())
        echo = subprocess.Popen(
            [sys.executable, *cmd],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            cwd=ROOT,
        )
        try:
            assert echo.stdout is not None
            if service:  # up once it answers
                t_up = time.monotonic() + 30.0
                while not back.is_set() and time.monotonic() < t_up:
                    bus.put(ping, payload)
                    back.wait(0.2)
            else:
                echo.stdout.readline()
            time.sleep(0.5)
            cpu0 = _proc_stats(echo.pid)[0]
            for _ in range(n):
                back.clear()
                t0 = time.perf_counter()
                bus.put(ping, payload)
                if back.wait(2.0):
                    out.append((time.perf_counter() - t0) * 1e3 / 2)
                time.sleep(period)
            cpu_ms = (_proc_stats(echo.pid)[0] - cpu0) * 1e3 / max(1, len(out))
        finally:
            if service:  # a service stops on a signal; the bare echo when its stdin closes
                echo.terminate()
            try:
                echo.communicate("", timeout=10)
            except subprocess.TimeoutExpired:  # never leave the echo behind
                echo.kill()
                echo.communicate()
    return out, cpu_ms


def _await_seq(done: Any, seq: int, until: float) -> None:
    """Block on the queue of completed ticks until ``seq`` is among them or ``until`` passes."""
    import queue

    while (left := until - time.perf_counter()) > 0:
        try:
            if done.get(timeout=left) >= seq:
                return
        except queue.Empty:
            return


def _sleep_until(target: float) -> None:
    """Sleep to a perf_counter time (short sleeps at the end: no overshoot of a whole tick)."""
    while time.perf_counter() < target:
        time.sleep(min(0.001, max(0.0, target - time.perf_counter())))


def bench_latency(
    cfg: LatencyBenchConfig | None = None, split: bool = False
) -> tuple[dict[str, Any], str]:
    """Control-loop latency: scan published -> cmd/safe received, through the launched graph at
    the lidar rate, per hop; the same cores called in one process as the baseline, in the same
    run; CPU % and peak RSS of each service. ``split``: the robot and laptop halves
    (``split_robot``, ``split_laptop``) with their routers and TLS link between them, the scan
    published and the safe command received at the robot's router."""
    import queue
    import tempfile
    from unittest import mock

    import msgpack

    from zenav import keys
    from zenav.eval.runner import make_stack
    from zenav.launch.graph import Graph, load_graph
    from zenav.launch.runner import Launcher
    from zenav.msg import Goal, Odom, encode
    from zenav.policy.lowlevel import LowLevelObs, subgoal_in_robot_frame
    from zenav.sim.world import FastWorld, load_sim_config
    from zenav.worlds.scenario import load_scenario

    cfg = cfg or load(LatencyBenchConfig, ROOT / "config/bench/latency.yaml")
    # the inputs: a drive through the scenario, recorded once, replayed to both pipelines
    w = FastWorld(load_scenario(cfg.scenario), load_sim_config())
    w.reset(cfg.seed)
    rb = w.robot
    n = cfg.ticks + cfg.warmup
    frames = []
    rng = np.random.default_rng(cfg.seed)
    for _ in range(n):
        frames.append((w.scan().copy(), w.odom(), w.time))
        w.step(*rng.uniform([0.1, -0.8], [0.6, 0.8]))
    x0, y0, yaw0 = frames[0][1][:3]
    goal = (x0 + cfg.goal_ahead * math.cos(yaw0), y0 + cfg.goal_ahead * math.sin(yaw0))

    # in-process baseline: the same cores, one call after the other
    from zenav.planning.highlevel import load_highlevel_config
    from zenav.policy.lowlevel import load_lowlevel_config

    # the policies the graph's services run by default (config/highlevel.yaml, lowlevel.yaml)
    stack = make_stack(load_highlevel_config().policy, load_lowlevel_config().policy, safety=True)
    stack.highlevel.set_goal(*goal, 1)
    angles = stack.pcfg.angles()
    inproc = []
    period = 1.0 / cfg.rate_hz
    t_start = time.perf_counter()
    for k, (ranges, (x, y, yaw, v, om), t) in enumerate(frames):
        # paced at the lidar rate like the graph's input, so both start each tick from the
        # same idle (cold caches, a sleeping CPU): the difference is the graph's own cost
        _sleep_until(t_start + k * period)
        t0 = time.perf_counter()
        perc = stack.perception.process_lidar(ranges, rb)
        dec = stack.highlevel.step(t, (x, y, yaw), perc.lomap, perc.mask, perc.update_distance)
        cmd = (0.0, 0.0)
        if dec.active:
            cmd = stack.lowlevel.act(
                LowLevelObs(
                    perc.ranges,
                    perc.pooled,
                    perc.points,
                    v,
                    om,
                    subgoal_in_robot_frame((x, y, yaw), dec.x, dec.y),
                    (x, y, yaw),
                    t,
                )
            )
        assert stack.safety is not None
        stack.safety.step(cmd[0], cmd[1], t, perc.ranges, angles, (x, y, yaw), t, t, (v, om))
        if k >= cfg.warmup:
            inproc.append((time.perf_counter() - t0) * 1e3)
        stack.highlevel.see((x, y, yaw), perc.lomap)  # off the path, as the service does

    # through the graph: every stage but the sim as processes; this process plays the sim
    def through(graph_file: str, split: bool, probes: bool, mode: str) -> dict[str, Any]:
        """:func:`one_pass` with the services' logs (and the split's throw-away keys) in a
        folder of their own: removed after a pass that went through, kept and named when one
        fails."""
        log_dir = Path(tempfile.mkdtemp(prefix="zenav-bench-"))
        try:
            out = one_pass(log_dir, graph_file, split, probes, mode)
        except BaseException:
            print(f"zenav bench latency: the services' logs are kept in {log_dir}", file=sys.stderr)
            raise
        shutil.rmtree(log_dir, ignore_errors=True)
        return out

    def one_pass(
        log_dir: Path, graph_file: str, split: bool, probes: bool, mode: str
    ) -> dict[str, Any]:
        """Time the ticks through one launched graph (or the split halves, whose launch files
        set the modes) with perception, the lowlevel and the filter in ``mode``. ``probes``: also stamp
        each stage's output, for the hops; without, this process subscribes to the safe
        command alone (each probe wakes it once more per tick, on the graph's cores)."""
        stages = ("perception", "highlevel", "lowlevel", "safety")
        modes = {nid: ["--set", f"mode={mode}"] for nid in stages}
        realtime = mode == "realtime" or split  # the split halves' launch files: real time
        probed = (keys.CONGESTION, keys.LOMAP, keys.SUBGOAL, keys.CMD_RAW) if probes else ()
        arrivals: dict[str, dict[int, float]] = {t: {} for t in (*probed, keys.CMD_SAFE)}
        done: queue.SimpleQueue[int] = queue.SimpleQueue()

        def on(topic: str, _k: str, payload: bytes) -> None:
            now = time.perf_counter()  # on the Zenoh thread: stamp and hand over only
            seq = int(msgpack.unpackb(payload, raw=False)["seq"])
            arrivals[topic][seq] = now
            if topic == keys.CMD_SAFE:
                done.put(seq)

        sent: dict[int, float] = {}
        stats_before: dict[str, tuple[float, float]] = {}
        peak: dict[str, float] = {}
        trace_dir = log_dir / "trace"
        with contextlib.ExitStack() as halves:
            if probes:
                # the probed pass also traces every service's messages (zenav/trace.py): the
                # services write their events when they stop, at the end of this block
                halves.enter_context(mock.patch.dict(os.environ, {TRACE_ENV: str(trace_dir)}))
            if split:
                # the robot half (safety; this process plays the sim through its router) and the
                # laptop half, on this machine, over TLS with throw-away keys
                from zenav.bus.zenoh_bus import CERTS_ENV
                from zenav.certs import CertsConfig, make_certs
                from zenav.launch.runner import free_port

                make_certs(CertsConfig(identities=["robot", "laptop"]), log_dir / "certs")
                halves.enter_context(
                    mock.patch.dict(os.environ, {CERTS_ENV: str(log_dir / "certs")})
                )

                def half(g: Graph, **where: Any) -> Launcher:
                    own = [nd for nd in g.nodes if nd.service in stages]
                    return halves.enter_context(
                        Launcher(g, own, log_dir=log_dir / g.name, console=None, **where)
                    )

                link = f"tls/localhost:{free_port()}"
                graph = load_graph(ROOT / cfg.split_robot)
                launcher = half(graph, listen=[link])
                laptop = half(
                    load_graph(ROOT / cfg.split_laptop),
                    connect=[link],
                    endpoint=f"tcp/127.0.0.1:{free_port()}",
                )
                laptop.wait_ready()
            else:
                graph = load_graph(ROOT / graph_file)
                nodes = [nd for nd in graph.nodes if nd.service in stages]
                launcher = halves.enter_context(
                    Launcher(graph, nodes, log_dir=log_dir, console=None, extra_args=modes)
                )
            launcher.wait_ready()
            bus = launcher.bus
            assert bus is not None
            ns = graph.namespace
            for topic in arrivals:
                bus.subscribe(keys.key(ns, topic), functools.partial(on, topic))
            time.sleep(1.0)
            for _ in range(5):
                bus.put(keys.key(ns, keys.GOAL), encode(Goal(x=goal[0], y=goal[1], id=1)))
                time.sleep(0.1)
            pids = launcher.pids()
            if split:
                pids.update(laptop.pids())
            t_start = time.perf_counter()
            for k, (ranges, (x, y, yaw, v, om), t) in enumerate(frames):
                if k == cfg.warmup:
                    stats_before = {nid: _proc_stats(pid) for nid, pid in pids.items()}
                    t_meas = time.perf_counter()
                _sleep_until(t_start + k * period)
                odom = encode(Odom(x=x, y=y, yaw=yaw, v=v, w=om, stamp=t, seq=k))
                scan = encode(rb.scan_message(ranges, t, k))
                bus.put(keys.key(ns, keys.ODOM), odom)
                sent[k] = time.perf_counter()
                bus.put(keys.key(ns, keys.SCAN), scan)
                # this process stays off the CPU and the GIL until the tick's safe command is in
                # (the arrivals are stamped on Zenoh's threads): the sim must not slow the graph
                # it times; the memory samples come after, between ticks
                _await_seq(done, k, sent[k] + period)
                if k % 10 == 0:
                    for nid, pid in pids.items():
                        peak[nid] = max(peak.get(nid, 0.0), _proc_stats(pid)[1])
            deadline = time.perf_counter() + 5.0
            while len(arrivals[keys.CMD_SAFE]) < n and time.perf_counter() < deadline:
                time.sleep(0.05)
            wall = time.perf_counter() - t_meas
            after = {nid: _proc_stats(pid) for nid, pid in pids.items()}
        cpu = {nid: 100.0 * (after[nid][0] - stats_before[nid][0]) / wall for nid in pids}
        for nid in pids:
            peak[nid] = max(peak.get(nid, 0.0), after[nid][1])
        meas = [k for k in range(cfg.warmup, n) if k in arrivals[keys.CMD_SAFE]]
        lost = (n - cfg.warmup) - len(meas)
        a = arrivals
        graph_ms = [(a[keys.CMD_SAFE][k] - sent[k]) * 1e3 for k in meas]
        # each stage from the arrival of its input here to that of its output (the planner's
        # input is the congestion; the maps come after it, needed only on ticks that choose)
        if not probes:
            return {"graph_ms": graph_ms, "hops": {}, "cpu": cpu, "peak": peak, "lost": lost}
        hops = {
            "perception": [
                (a[keys.CONGESTION][k] - sent[k]) * 1e3 for k in meas if k in a[keys.CONGESTION]
            ],
            "perception maps (off the path)": [
                (a[keys.LOMAP][k] - sent[k]) * 1e3 for k in meas if k in a[keys.LOMAP]
            ],
            "highlevel": [
                (a[keys.SUBGOAL][k] - a[keys.CONGESTION][k]) * 1e3
                for k in meas
                if k in a[keys.SUBGOAL] and k in a[keys.CONGESTION]
            ],
            # real time, the lowlevel waits for no sub-goal: its hop starts with the scan
            "lowlevel": [
                (a[keys.CMD_RAW][k] - (sent[k] if realtime else a[keys.SUBGOAL][k])) * 1e3
                for k in meas
                if k in a[keys.CMD_RAW] and (realtime or k in a[keys.SUBGOAL])
            ],
            "safety": [
                (a[keys.CMD_SAFE][k] - a[keys.CMD_RAW][k]) * 1e3
                for k in meas
                if k in a[keys.CMD_RAW]
            ],
        }
        steps = timeline(read_traces(trace_dir), sent, set(meas)) if trace_dir.is_dir() else []
        return {
            "graph_ms": graph_ms,
            "hops": hops,
            "cpu": cpu,
            "peak": peak,
            "lost": lost,
            "timeline": steps,
        }

    def timed_graph(graph_file: str, split: bool, mode: str) -> dict[str, Any]:
        """The end-to-end ticks of a pass with no probe, the hops of a second pass with them."""
        e2e = through(graph_file, split, False, mode)
        probed = through(graph_file, split, True, mode)
        peak = {nid: max(e2e["peak"][nid], probed["peak"].get(nid, 0.0)) for nid in e2e["peak"]}
        return {
            **e2e,
            "peak": peak,
            "hops": probed["hops"],
            "probed_ms": probed["graph_ms"],
            "timeline": probed["timeline"],
        }

    rt = cfg.mode == "realtime" or split
    main = timed_graph(cfg.graph, split, cfg.mode)
    # the same graph with perception and the planners composed in one process, in the same run
    comp = timed_graph(cfg.composed, False, cfg.mode) if cfg.composed and not split else None
    # the same graph in lockstep, as evaluation runs it: each tick waits for its own sub-goal
    lock = (
        through(cfg.graph, False, False, "lockstep")
        if cfg.compare_lockstep and rt and not split
        else None
    )
    graph_ms, hops, cpu, peak, lost = (main[k] for k in ("graph_ms", "hops", "cpu", "peak", "lost"))

    scan_bytes = len(frames[0][0]) * 4
    floor_ms, floor_cpu = zenoh_hop_floor(
        "config/zenoh/local.json5", cfg.ticks, 1.0 / cfg.rate_hz, scan_bytes
    )
    runtime_ms, runtime_cpu = zenoh_hop_floor(
        "config/zenoh/local.json5", cfg.ticks, 1.0 / cfg.rate_hz, scan_bytes, service=True
    )
    floor, runtime = stats(floor_ms), stats(runtime_ms)
    sg, si, sp = stats(graph_ms), stats(inproc), stats(main["probed_ms"])
    # where the cores go: the services' CPU per tick, and the messages a tick delivers to the
    # services (the probed pass's traces; each is a Zenoh delivery between processes unless
    # the graph composes its sender and receiver in one process)
    tick_cpu = sum(cpu.values()) / 100.0 * period * 1e3
    deliveries = sum(r["n"] for r in main["timeline"] if r["kind"] == "recv") / max(
        1, len(main["probed_ms"])
    )
    res: dict[str, Any] = {
        "latency_ms": {
            "graph": {"p50": sg["median"], "p99": sg["p99"], **sg},
            "inproc": {"p50": si["median"], "p99": si["p99"], **si},
            "graph_probed": {"p50": sp["median"], "p99": sp["p99"], **sp},
        },
        "hops_ms": {h: stats(v) for h, v in hops.items() if v},
        "zenoh_hop_ms": floor,
        "service_hop_ms": runtime,
        "zenoh_hop_cpu_ms": floor_cpu,
        "service_hop_cpu_ms": runtime_cpu,
        "tick_cpu_ms": tick_cpu,
        "deliveries_per_tick": deliveries,
        "overhead_p50_ms": sg["median"] - si["median"],
        "ratio_p50": sg["median"] / si["median"],
        "rss_mb": peak,
        "cpu_percent": cpu,
        "lost": lost,
        "rate_hz": cfg.rate_hz,
        "mode": "realtime" if rt else "lockstep",
        "timeline_ms": main["timeline"],
    }

    def beside(graph_file: str, run: dict[str, Any], what: str) -> tuple[dict[str, Any], str]:
        """A graph timed beside the main one: its figures, and its row of the table."""
        st = stats(run["graph_ms"])
        over = st["median"] - si["median"]
        fig = {
            "graph": graph_file,
            "latency_ms": {"p50": st["median"], "p99": st["p99"], **st},
            "overhead_p50_ms": over,
            "cpu_percent": run["cpu"],
            "lost": run["lost"],
        }
        row = f"| {what} | {st['min']:.2f} | {st['median']:.2f} | {st['p99']:.2f} (overhead {over:.2f}) |"
        return fig, row

    comp_rows: list[str] = []
    if lock is not None:
        what = "through the graph in lockstep, as evaluation runs it (each tick waits for its own sub-goal)"
        res["lockstep"], row = beside(cfg.graph, lock, what)
        comp_rows.append(row)
    if comp is not None:
        what = f"through `{cfg.composed}` (perception and both planners in one process)"
        res["composed"], row = beside(cfg.composed, comp, what)
        res["composed"]["hops_ms"] = {h: stats(v) for h, v in comp["hops"].items() if v}
        res["composed"]["rss_mb"] = comp["peak"]
        comp_rows.append(row)
    lines = [
        f"Scans of a drive through `{cfg.scenario}` (1080 beams) published at {cfg.rate_hz:.0f} Hz to the launched perception, highlevel ({load_highlevel_config().policy}), lowlevel ({load_lowlevel_config().policy}) and safety services on loopback; "
        + (
            f"split as deployed: safety in the robot half (`{cfg.split_robot}`), the rest in the laptop half (`{cfg.split_laptop}`), each behind its router, the halves linked by mutual TLS; scans published and safe commands received at the robot's router; "
            if split
            else ""
        )
        + (
            "all four in real time, as a robot runs them (the command acts on the newest sub-goal, which the high level sends for the tick before, and the lowlevel's hop below starts with the scan; perception and the high level take each tick `realtime_defer_s` after it arrives, once the control path has had the cores, so their hops below start that late); "
            if rt
            else "all four in lockstep, as evaluation runs them; "
        )
        + f"this process plays the sim. {len(graph_ms)} ticks timed ({lost} lost). The end-to-end figures come from a pass in which this process subscribes to the safe command alone; the hops from a second pass that also stamps each stage's output (every probe wakes one more process per message on the graph's two cores). Command: `zenav bench {'split' if split else 'latency'}`.",
        "",
        "| scan -> cmd/safe [ms] | min | median | p99 |",
        "|---|---|---|---|",
        f"| through the graph | {sg['min']:.2f} | {sg['median']:.2f} | **{sg['p99']:.2f}** (target p99 <= 5) |",
        f"| the same cores in one process | {si['min']:.2f} | {si['median']:.2f} | {si['p99']:.2f} |",
        f"| graph overhead at p50 | | **{res['overhead_p50_ms']:.2f}** (target <= 1.5); graph / in-process {res['ratio_p50']:.1f}x | |",
        *comp_rows,
        f"| through the graph, probed at every hop (the pass the hops below come from) | {sp['min']:.2f} | {sp['median']:.2f} | {sp['p99']:.2f} |",
        "",
        "| hop [ms] | min | median | p99 |" + (" composed: median | p99 |" if comp else ""),
        "|---|---|---|---|" + ("---|---|" if comp else ""),
        *[
            f"| {h} | {st['min']:.2f} | {st['median']:.2f} | {st['p99']:.2f} |"
            + (
                f" {res['composed']['hops_ms'][h]['median']:.2f} | {res['composed']['hops_ms'][h]['p99']:.2f} |"
                if comp and h in res["composed"]["hops_ms"]
                else ""
            )
            for h, st in res["hops_ms"].items()
        ],
        f"| one bare Zenoh hop (echo process, same rate and scan size; its CPU {floor_cpu:.2f} ms a message in and out) | {floor['min']:.2f} | {floor['median']:.2f} | {floor['p99']:.2f} |",
        f"| one hop through the service runtime (echo service: decode, queue, loop, encode; its CPU {runtime_cpu:.2f} ms) | {runtime['min']:.2f} | {runtime['median']:.2f} | {runtime['p99']:.2f} |",
        "",
        "| service | CPU % | peak RSS [MB] |",
        "|---|---|---|",
        *[f"| {nid} | {cpu[nid]:.0f} | {peak[nid]:.0f} |" for nid in cpu],
        *(
            [
                f"| {nid} (composed) | {comp['cpu'][nid]:.0f} | {comp['peak'][nid]:.0f} |"
                for nid in comp["cpu"]
                if nid not in cpu
            ]
            if comp
            else []
        ),
        "",
        "Targets: no service above 400 MB RSS, the non-torch services below 150 MB.",
        "",
        f"Where the cores go: the services used {tick_cpu:.1f} ms of CPU a tick together (the CPU % column x {period * 1e3:.0f} ms), where the same cores in one process compute for {si['median']:.1f} ms (median); a tick delivered {deliveries:.1f} messages to the services (the probed pass's traces; between processes unless the graph composes some), each costing the echo process above {floor_cpu:.2f} ms of CPU in and out before any service code.",
        *(
            [
                "",
                "One tick through the graph, traced on the probed pass:",
                "",
                *timeline_table(main["timeline"]),
            ]
            if main["timeline"]
            else []
        ),
    ]
    return res, "\n".join(lines)


@dataclass(frozen=True)
class PolicyBenchConfig:
    """scenario, seed: where the observations come from; steps: timed decisions per level;
    warmup: untimed calls."""

    scenario: str = "home2"
    seed: int = 0
    steps: int = 300
    warmup: int = 20
    paced_steps: int = 100
    rate_hz: float = 10.0


def bench_policy(cfg: PolicyBenchConfig | None = None) -> tuple[dict[str, Any], str]:
    """Inference per step of both learned levels, observation assembly included, on the
    single thread the services use: the low level from perception outputs (pooling and
    obstacle encoding done, as the service receives them) to (v, w); the high level from a
    LOMap and mask to a sector."""
    import dataclasses

    import torch

    from zenav.perception.core import LoMapHistory, Perception, load_perception_config
    from zenav.planning.ddqn import DDQNPolicy
    from zenav.planning.highlevel import HighLevelObs, load_highlevel_config, make_subgoal_policy
    from zenav.planning.qnet import load_qnet
    from zenav.policy.lowlevel import (
        LearnedPolicy,
        LowLevelObs,
        load_lowlevel_config,
        make_motion_policy,
        reads_scan,
    )
    from zenav.policy.nets import load_actor
    from zenav.sim.world import make_world
    from zenav.worlds.scenario import load_scenario

    cfg = cfg or load(PolicyBenchConfig, ROOT / "config/bench/policy.yaml")
    pcfg = load_perception_config()
    world = make_world("fast", load_scenario(cfg.scenario))
    world.reset(cfg.seed)
    rb = world.robot
    out = Perception(pcfg).process_lidar(world.scan(), rb)
    res: dict[str, Any] = {"policy_ms": {}, "paced_ms": {}}
    rows: list[tuple[str, dict[str, float], dict[str, float]]] = []

    def row(
        key: str, label: str, fn: Callable[[], Any], before: Callable[[], Any] | None = None
    ) -> None:
        st = stats(timed(fn, cfg.steps, cfg.warmup, before=before))
        paced = stats(timed(fn, cfg.paced_steps, 0, 1.0 / cfg.rate_hz, before))
        res["policy_ms"][key], res["paced_ms"][key] = st, paced
        rows.append((label, st, paced))

    obs = LowLevelObs(out.ranges, out.pooled, out.points, 0.3, 0.1, (3.0, 1.0))
    for name in ("cpo", "ppo"):
        lcfg = dataclasses.replace(load_lowlevel_config(), policy=name)
        pol = make_motion_policy(lcfg, pcfg)
        tracks = " + scan (crowd switch)" if reads_scan(lcfg) else ""
        label = f"low level ({name}): obstacles{tracks} + odom + sub-goal -> (v, w)"
        row(f"lowlevel_{name}", label, functools.partial(pol.act, obs))
        if isinstance(pol, LearnedPolicy) and pol.crowd is not None:
            # as the service splits the tick: the crowd switch on its own (lockstep: once scan
            # and odometry are in; real time: after the command), the rest when the tick is
            early = functools.partial(pol.prepare, obs.ranges, obs.pose, obs.stamp)
            split = f"low level ({name}) as the service splits it:"
            row(
                f"lowlevel_{name}_prepare",
                f"{split} scan + odom -> crowd switch (lockstep: early; real time: after the command)",
                early,
            )
            row(
                f"lowlevel_{name}_tick",
                f"{split} obstacles + odom + sub-goal -> (v, w), switch prepared (the tick's path)",
                functools.partial(pol.act, obs),
                early,
            )
        if name == "cpo" and isinstance(pol, LearnedPolicy):
            # the baseline: the same step with the actor's forward pass in torch
            actor = load_actor(pol.path, pol.spec, lcfg.hidden, name)

            def torch_mean(x: np.ndarray, actor: Any = actor) -> np.ndarray:
                with torch.no_grad():
                    return actor(torch.from_numpy(x)).numpy()

            base = make_motion_policy(
                dataclasses.replace(load_lowlevel_config(), policy=name), pcfg
            )
            assert isinstance(base, LearnedPolicy)
            base.mean = torch_mean  # type: ignore[assignment]
            row(
                "lowlevel_cpo_torch",
                label + ", forward pass in torch (baseline)",
                functools.partial(base.act, obs),
            )
    hcfg = dataclasses.replace(load_highlevel_config(), policy="ddqn")
    for key, fast in (("highlevel_ddqn", True), ("highlevel_ddqn_torch", False)):
        hl = make_subgoal_policy(hcfg, pcfg)
        assert isinstance(hl, DDQNPolicy)
        if not fast:  # the baseline: the Q-network in torch
            hl.net, hl.fast = load_qnet(hl.path, hl.spec, hcfg.hidden), None
        hist = LoMapHistory(4)

        def decide(hl: DDQNPolicy = hl, hist: LoMapHistory = hist) -> None:
            hl.choose(HighLevelObs(hist.push(out.lomap), out.mask, (8.0, 0.5)))

        label = "high level (ddqn): LOMap stack + mask + goal -> sector"
        row(key, label + ("" if fast else ", network in torch (baseline)"), decide)
    md = [
        f"Scenario {cfg.scenario}, one thread (as the services run); target p99 <= 1 ms "
        "for the low level's share of the tick's path, history assembly included (the "
        "service runs the crowd switch apart: in lockstep as soon as scan and odometry are in, "
        "in real time after the tick's command, a tick behind). "
        "Each step timed back to back, and "
        f"once every {1.0 / cfg.rate_hz:.1f} s as the services call it ({cfg.paced_steps} "
        "calls; a call after 100 ms of sleep finds its caches cold). The deployed networks run "
        "in numpy; the torch forward passes of the same weights are the baseline.",
        "",
        "| step | min [ms] | median [ms] | p99 [ms] | paced: median [ms] | p99 [ms] |",
        "|---|---|---|---|---|---|",
    ]
    md += [
        f"| {n} | {v['min']:.3f} | {v['median']:.3f} | {v['p99']:.3f} | {p['median']:.3f} | {p['p99']:.3f} |"
        for n, v, p in rows
    ]
    return res, "\n".join(md) + "\n"


@dataclass(frozen=True)
class TrainBenchConfig:
    """lowlevel_iterations: timed iterations of each low-level trainer (after one untimed);
    highlevel_steps: timed agent decisions of the high-level trainer (one update each);
    highlevel_demos: demonstrations collected first; highlevel_config: the high-level recipe
    timed (its network's input planes are what an update costs most)."""

    lowlevel_iterations: int = 3
    highlevel_steps: int = 100
    highlevel_demos: int = 10
    highlevel_config: str = "config/train/highlevel_trail.yaml"


def bench_train(cfg: TrainBenchConfig | None = None) -> tuple[dict[str, Any], str]:
    """Env-steps/s and updates/s of each trainer on its real configs (collection, update and
    critic fitting as in training; evaluation excluded)."""
    import dataclasses

    import torch

    from zenav.train import highlevel as hl
    from zenav.train.lowlevel import Trainer, load_train_config
    from zenav.train.lowlevel_env import load_env_config

    cfg = cfg or load(TrainBenchConfig, ROOT / "config/bench/train.yaml")
    res: dict[str, Any] = {"train": {}}
    md = [
        "| trainer | env steps/s | updates/s | what one update is |",
        "|---|---|---|---|",
    ]
    runs = [(algo, full) for algo in ("cpo", "ppo") for full in (False, True)]
    for algo, full in runs:
        tcfg = load_train_config(f"config/train/lowlevel_{algo}.yaml")
        tr = Trainer(tcfg, load_env_config(tcfg.env))
        if full:  # where the curriculum ends: the most pedestrians, the slowest iterations
            tr.steps = math.ceil(tcfg.curriculum_frac * tcfg.total_steps)
        tr.collect()  # untimed warm-up; the envs start at the curriculum's range then
        t_env = t_upd = 0.0
        n = 0
        for _ in range(cfg.lowlevel_iterations):
            t0 = time.perf_counter()
            batch, _ = tr.collect()
            t1 = time.perf_counter()
            tr.update_cpo(batch) if algo == "cpo" else tr.update_ppo(batch)
            tr.update_critics(batch)
            t_upd += time.perf_counter() - t1
            t_env += t1 - t0
            n += len(batch.obs)
        r = {
            "env_steps_per_s": n / t_env,
            "updates_per_s": cfg.lowlevel_iterations / t_upd,
            "steps_per_s_overall": n / (t_env + t_upd),
            "batch": len(batch.obs),
            "threads": torch.get_num_threads(),
        }
        r["max_pedestrians"] = tr.env.max_peds
        res["train"][f"lowlevel_{algo}" + ("_full_curriculum" if full else "")] = r
        phase = "at the curriculum's end" if full else "first iterations"
        md.append(
            f"| low level {algo}, {phase} (up to {r['max_pedestrians']} pedestrians) | "
            f"{r['env_steps_per_s']:.0f} (with updates: "
            f"{r['steps_per_s_overall']:.0f}) | {r['updates_per_s']:.2f} | one "
            f"{'CPO step + critics' if algo == 'cpo' else 'PPO epochs + critics'} on "
            f"{r['batch']} steps |"
        )
    dcfg = hl.load_dqn_config(cfg.highlevel_config)
    dcfg = dataclasses.replace(dcfg, demo_episodes=cfg.highlevel_demos)
    htr = hl.Trainer(dcfg, hl.load_hl_env_config(dcfg.env))
    htr.collect_demos(progress=False)
    t_env = t_upd = 0.0
    steps = 0
    obs, _ = htr.env.reset(seed=0)
    while steps < cfg.highlevel_steps:
        t0 = time.perf_counter()
        obs, _, term, trunc, _ = htr.env.step(hl.explore(htr.learner, obs, 0.1, htr.rng))
        if term or trunc:
            obs, _ = htr.env.reset(seed=steps)
        t1 = time.perf_counter()
        htr.learner.update(htr.sample(dcfg.batch))
        t_upd += time.perf_counter() - t1
        t_env += t1 - t0
        steps += 1
    r = {"env_steps_per_s": steps / t_env, "updates_per_s": steps / t_upd, "batch": dcfg.batch}
    res["train"]["highlevel_ddqn"] = r
    md.append(
        f"| high level ddqn (`{cfg.highlevel_config}`) | {r['env_steps_per_s']:.1f} decisions | "
        f"{r['updates_per_s']:.1f} | "
        f"one double-DQN + margin step on {dcfg.batch} transitions (with relabelling) |"
    )
    md.append("")
    md.append(
        "Env steps of the low level are control ticks summed over the 32 batched envs; the "
        "high level's are decisions (each drives the robot to a sub-goal and rebuilds the LOMap)."
    )
    return res, "\n".join(md) + "\n"


def write_section(
    name: str, title: str, body: str, info: dict[str, Any], path: Path = BENCH_MD
) -> None:
    """Replace (or append) the section ``name`` of docs/benchmarks.md."""
    head = "# Benchmarks\n\nWritten by `zenav bench`; each section keeps the machine, date and commit it ran on.\n"
    text = path.read_text() if path.exists() else head
    where = f"Machine: {info['cpu']}, {info['cores']} cores, Python {info['python']}; {info['date']}; commit {info['commit']}."
    block = f"<!-- bench:{name} -->\n## {title}\n\n{where}\n\n{body}\n<!-- /bench:{name} -->"
    pat = re.compile(rf"<!-- bench:{name} -->.*?<!-- /bench:{name} -->", re.S)
    text = (
        pat.sub(lambda _m: block, text)
        if pat.search(text)
        else text.rstrip() + "\n\n" + block + "\n"
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(text)
    tmp.replace(path)


BENCHES: dict[str, tuple[str, Callable[[], tuple[dict[str, Any], str]]]] = {
    "sim": ("Simulators", bench_sim),
    "safety": ("Safety filter", bench_safety),
    "latency": ("Control-loop latency", bench_latency),
    "split": (
        "Control-loop latency across the robot/laptop split",
        lambda: bench_latency(split=True),
    ),
    "policy": ("Policy inference", bench_policy),
    "train": ("Training throughput", bench_train),
}


def run(which: str, json_out: str | None, write_md: bool = True) -> dict[str, Any]:
    names = list(BENCHES) if which == "all" else [which]
    info = machine()
    out: dict[str, Any] = {"machine": info}
    for n in names:
        title, fn = BENCHES[n]
        res, md = fn()
        out.update(res if len(names) == 1 else {n: res})
        if len(names) > 1:
            out.update(
                {
                    k: v
                    for k, v in res.items()
                    if k in ("scan_ms", "steps_per_s", "latency_ms", "rss_mb", "policy_ms", "train")
                }
            )
        if write_md:
            write_section(n, title, md, info)
    if json_out:
        Path(json_out).parent.mkdir(parents=True, exist_ok=True)
        Path(json_out).write_text(json.dumps(out, indent=2))
    return out
