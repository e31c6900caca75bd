"""The ``zenav`` command line."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from zenav.errors import ZenavError

#: ``zenav eval --policy`` presets (zenav/eval/runner.py: PRESETS holds the stages).
PRESET_HELP = {
    "dwa": "direct sub-goal + DWA",
    "cpo": "direct sub-goal + the CPO policy (low level alone)",
    "ppo": "direct sub-goal + the PPO policy (low level alone)",
    "hrl": "the hierarchy: DDQN sub-goals + the CPO policy (the paper's system)",
    "hrl-ppo": "DDQN sub-goals + the PPO policy",
    "oracle-cpo": "map-based upper bound: sub-goals along the shortest path + the CPO policy",
    "oracle-sectors-cpo": "the sub-goal mask's upper bound: the allowed sector nearest the goal "
    "by A* distance (the map's) + the CPO policy",
    "local-cpo": "mapless local planner: the allowed sector nearest the goal by a Dijkstra "
    "distance over the current LOMap (config/local_planner.yaml) + the CPO policy",
}

#: The laptop half of a split: ``zenav goal`` joins it where its nodes do.
LAPTOP_GRAPH = "launch/laptop.yaml"

if TYPE_CHECKING:
    from zenav.bus.zenoh_bus import ZenohBus


def _cmd_launch(a: argparse.Namespace) -> int:
    from zenav.launch.graph import load_graph
    from zenav.launch.runner import Launcher, run_foreground

    g = load_graph(a.graph)
    nodes = g.select(a.only, a.exclude, a.machine)
    launcher = Launcher(
        g, nodes, log_dir=a.log_dir, connect=a.connect, endpoint=a.endpoint, listen=a.listen
    )
    return run_foreground(launcher, status_every_s=a.status_every)


def _cmd_graph(a: argparse.Namespace) -> int:
    from zenav.launch.graph import describe, load_graph, to_dot, validate

    g = load_graph(a.graph)
    ios = validate(g)
    print(to_dot(g, ios) if a.dot else describe(g, ios))
    return 0


def _cmd_scenario(a: argparse.Namespace) -> int:
    from zenav.worlds.scenario import load_scenario, shipped

    if a.action == "list":
        for n in shipped():
            sc = load_scenario(n)
            print(
                f"{n:<12} {sc.bounds[2] - sc.bounds[0]:.0f} x {sc.bounds[3] - sc.bounds[1]:.0f} m, {len(sc.tasks)} tasks, {sc.pedestrians.describe()}"
            )
        return 0
    if not a.target:
        raise ZenavError("scenario show/check needs NAME or FILE")
    sc = load_scenario(a.target)
    if a.action == "check":
        g = sc.geometry()
        print(
            f"{sc.source}: ok ({len(g.segments)} segments, {len(g.circles)} cylinders, {len(sc.tasks)} tasks, {sc.pedestrians.describe()})"
        )
        return 0
    from zenav.worlds.draw import save_scenario_png

    out = a.out or f"{sc.name}.png"
    save_scenario_png(sc, out)
    print(f"wrote {out}")
    return 0


def _cmd_bench(a: argparse.Namespace) -> int:
    from zenav.bench import run

    out = run(a.which, a.json, write_md=not a.no_md)
    print(json.dumps({k: v for k, v in out.items() if k != "machine"}, indent=2))
    return 0


def _cmd_demo(a: argparse.Namespace) -> int:
    import dataclasses
    from pathlib import Path

    from zenav.demo import load_demo_config, run_demo

    cfg = load_demo_config(a.config)
    changes = {
        k: v
        for k, v in (
            ("scenario", a.scenario),
            ("seed", a.seed),
            ("task", a.task),
            ("backend", a.backend),
        )
        if v is not None
    }
    cfg = dataclasses.replace(cfg, **changes)
    res = run_demo(cfg, Path(a.out), headless=a.headless, gif=a.gif)
    return 0 if res.get("reached") else 1


def _cmd_eval(a: argparse.Namespace) -> int:
    from pathlib import Path

    from zenav.eval.metrics import markdown_table
    from zenav.eval.runner import PRESETS, EvalSpec, evaluate

    hl, ll = PRESETS[a.policy]
    hl = a.highlevel or hl
    ll = a.lowlevel or ll
    spec = EvalSpec(
        scenario=a.scenario,
        highlevel=hl,
        lowlevel=ll,
        episodes=a.episodes,
        seed=a.seed,
        peds=a.peds,
        ped_speed=a.ped_speed,
        backend=a.backend,
        task=a.task,
        safety=a.safety == "on",
        graph=a.graph,
        lidar_noise=a.lidar_noise,
        highlevel_model=a.highlevel_model or "",
        lowlevel_model=a.lowlevel_model or "",
        crowd_model=a.crowd_model or "",
        tie_margin=a.tie_margin,
        watchdog=None if a.watchdog is None else a.watchdog == "on",
    )
    records = (
        Path(a.records)
        if a.records
        else (Path(a.json).with_suffix(".episodes.jsonl") if a.json else None)
    )
    summary, _ = evaluate(spec, records, progress=not a.quiet)
    label = (
        f"{a.scenario} {a.policy}"
        + (" +safety" if a.safety == "on" else "")
        + (f" watchdog={a.watchdog}" if a.watchdog is not None else "")
        + (f" peds={a.peds}" if a.peds is not None else "")
        + (f" v={a.ped_speed}" if a.ped_speed is not None else "")
        + (f" noise={a.lidar_noise}" if a.lidar_noise is not None else "")
    )
    print(markdown_table({label: summary}))
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps(summary, indent=2))
    return 0


def _cmd_models(a: argparse.Namespace) -> int:
    import datetime
    from pathlib import Path

    from zenav.policy.modelfile import convert_model

    date = datetime.date.today().isoformat()
    for f in a.files:
        out = convert_model(Path(f), date)
        print(f"wrote {out} (and {out.with_suffix('.json').name})")
    return 0


def _train_side_by_side(a: argparse.Namespace, configs: list[str]) -> int:
    """Several low-level recipes at once, each in a process of its own on one core (numba and
    torch one thread each), with one progress bar over their summed steps; each run's output
    goes to ``train.out`` in its run folder. Interrupted, the runs stop at their last
    checkpoint and resume with ``--resume``."""
    import dataclasses
    import os
    import subprocess
    import time

    import numpy as np
    from tqdm import tqdm

    from zenav.config import ROOT, project_path
    from zenav.train.common import log_columns
    from zenav.train.lowlevel import load_train_config

    if a.out or a.run_dir:
        print("zenav train: --out and --run-dir name one run, not several", file=sys.stderr)
        return 2
    runs = []
    for f in configs:
        cfg = load_train_config(f)
        if cfg.algo != a.algo:
            print(f"zenav train: {f} is a {cfg.algo} config, not {a.algo}", file=sys.stderr)
            return 2
        runs.append((f, dataclasses.replace(cfg, total_steps=a.steps or cfg.total_steps)))
    env = {**os.environ, "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    procs = []
    for f, cfg in runs:
        run_dir = project_path(cfg.run_dir)
        run_dir.mkdir(parents=True, exist_ok=True)
        cmd = [sys.executable, "-m", "zenav.cli", "train", "lowlevel", "--algo", a.algo]
        cmd += ["--config", f, "--quiet", *(["--resume"] if a.resume else [])]
        cmd += ["--steps", str(a.steps)] if a.steps else []
        with (run_dir / "train.out").open("w") as out:
            procs.append(
                subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=out, stderr=subprocess.STDOUT)
            )

    def steps_done() -> int:
        """The runs' steps so far, from their logs (a row being written reads as missing)."""
        total = 0
        for _, cfg in runs:
            log = project_path(cfg.run_dir) / "log.csv"
            cols = log_columns(log) if log.exists() else None
            steps = cols.get("steps") if cols is not None else None
            if steps is not None and np.isfinite(steps).any():
                total += int(np.nanmax(steps))
        return total

    budget = sum(cfg.total_steps for _, cfg in runs)
    try:
        with tqdm(
            total=budget, unit="step", desc=f"train {len(runs)} runs", disable=a.quiet
        ) as bar:
            while any(p.poll() is None for p in procs):
                bar.n = min(budget, steps_done())
                bar.refresh()
                time.sleep(1.0)
            bar.n = min(budget, steps_done())
            bar.refresh()
    finally:
        for p in procs:  # interrupted: the runs keep their checkpoints
            if p.poll() is None:
                p.terminate()
                p.wait()
    rc = 0
    for (f, cfg), p in zip(runs, procs, strict=True):
        lines = (project_path(cfg.run_dir) / "train.out").read_text().strip().splitlines()
        last = lines[-1] if lines else ""
        if p.returncode:
            print(f"zenav train: {f} failed ({p.returncode}): {last}", file=sys.stderr)
            rc = rc or p.returncode
        else:
            print(last)
    return rc


def _cmd_train(a: argparse.Namespace) -> int:
    import dataclasses

    configs = a.config or []
    if len(configs) > 1:
        if a.level != "lowlevel":
            print(
                "zenav train: several configs train side by side for lowlevel only", file=sys.stderr
            )
            return 2
        return _train_side_by_side(a, configs)
    a.config = configs[0] if configs else None
    if a.out:
        from pathlib import Path

        from zenav.policy.modelfile import check_model_path

        try:
            check_model_path(Path(a.out))
        except ValueError as e:
            print(f"zenav train: --out {e}", file=sys.stderr)
            return 2
    over: dict[str, object] = {
        k: v for k, v in (("total_steps", a.steps), ("model", a.out), ("run_dir", a.run_dir)) if v
    }
    if a.level == "ablation":
        from zenav.train import highlevel

        acfg = highlevel.load_ablation_config(a.config or "config/train/ablation.yaml")
        summary = highlevel.run_ablation(acfg, resume=True, progress=not a.quiet)
        for label, r in summary.items():
            print(
                f"{label}: held-out SR {r['eval_SR']:.1f} %, {r['eval_subgoals']:.1f} sub-goals, "
                f"return {r['eval_return']:.1f} ({r['steps']} decisions, {r['wall_time_s']:.0f} s)"
            )
        print(f"wrote {acfg.figure} and {acfg.summary}")
        return 0
    if a.level == "validate":
        from zenav.train.highlevel import load_validate_config, validate

        vcfg = load_validate_config(a.config[0] if a.config else "config/train/validate.yaml")
        detours = tuple(vcfg.detour_ratios)
        episodes = a.episodes if a.episodes is not None else vcfg.episodes
        seed = a.seed if a.seed is not None else vcfg.seed
        for name, r in validate(a.models or vcfg.models, episodes, seed, None, detours).items():
            shares = ", ".join(f"{r[f'over_{k:g}x']:.0f} % over {k:g} x" for k in detours)
            print(
                f"{name}: SR {r['SR']:.1f} %, {r['subgoals']:.1f} sub-goals per episode "
                f"({r['subgoals_success']:.1f} when it succeeds), return {r['return']:.1f}; "
                f"way / shortest median {r['way_median']:.2f}, mean {r['way_mean']:.2f}"
                + (f", {shares}" if shares else "")
            )
        return 0
    if a.level == "highlevel":
        from zenav.train import highlevel

        hcfg = highlevel.load_dqn_config(a.config or "config/train/highlevel_trail.yaml")
        hcfg = dataclasses.replace(hcfg, **over)  # type: ignore[arg-type]
        path = highlevel.train(hcfg, resume=a.resume, progress=not a.quiet)
        meta = json.loads(path.with_suffix(".json").read_text())
        print(
            f"{path}: {meta['steps']} decisions, {meta['updates']} updates in "
            f"{meta['wall_time_s']:.0f} s; held-out {meta['eval']}; references "
            f"{meta['references']}"
        )
        return 0
    from zenav.train.lowlevel import load_train_config, train

    cfg = load_train_config(a.config or f"config/train/lowlevel_{a.algo}.yaml")
    if cfg.algo != a.algo:
        print(f"zenav train: {a.config} is a {cfg.algo} config, not {a.algo}", file=sys.stderr)
        return 2
    cfg = dataclasses.replace(cfg, **over)  # type: ignore[arg-type]
    path = train(cfg, resume=a.resume, progress=not a.quiet)
    meta = json.loads(path.with_suffix(".json").read_text())
    print(
        f"{path}: {meta['steps']} steps in {meta['wall_time_s']:.0f} s "
        f"({meta['steps_per_s']:.0f} steps/s); held-out evaluation {meta['eval']}"
    )
    return 0


def _cmd_report(a: argparse.Namespace) -> int:
    from zenav.eval.metrics import markdown_table
    from zenav.eval.report import load_report_config, report

    cfg = load_report_config(a.config)
    cmd = "zenav report" + (f" --episodes {a.episodes}" if a.episodes else "")
    res = report(
        cfg,
        episodes=a.episodes,
        workers=a.workers,
        scenario=a.scenario,
        ray_address=a.ray,
        figures=not a.no_figures,
        progress=not a.quiet,
        write=not a.no_write,
        cmd=cmd,
    )
    print(markdown_table(res))
    return 0


def _open_bus(a: argparse.Namespace) -> ZenohBus:
    from zenav.bus.zenoh_bus import ZenohBus, zenoh_config

    return ZenohBus(zenoh_config(a.zenoh, connect=a.connect, listen=a.listen))


def _cmd_record(a: argparse.Namespace) -> int:
    import signal
    import threading
    import time

    from zenav import keys
    from zenav.viz.recorder import Recorder

    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    with _open_bus(a) as bus:
        rec = Recorder(bus, a.keys or [keys.everything(a.ns)], a.out)
        print(f"recording {', '.join(a.keys or [keys.everything(a.ns)])} to {a.out} (Ctrl-C stops)")
        t0 = time.monotonic()
        while not stop.is_set() and (a.duration is None or time.monotonic() - t0 < a.duration):
            stop.wait(0.2)
        counts = rec.close()
    print(f"wrote {a.out}: {sum(counts.values())} messages on {len(counts)} channels")
    for k, n in sorted(counts.items()):
        print(f"  {k}: {n}")
    return 0


def _cmd_goal(a: argparse.Namespace) -> int:
    import json
    import time
    from pathlib import Path

    from zenav.config import ROOT, read_yaml
    from zenav.goal import send_goal, sim_goal

    # by default, join the laptop half where its own nodes do (launch/laptop.yaml)
    laptop = read_yaml(ROOT / LAPTOP_GRAPH)
    a.connect = a.connect or [laptop["endpoint"]]
    a.zenoh = a.zenoh or laptop["zenoh"]
    if a.from_sim == (a.x is not None):
        raise SystemExit("zenav goal: give X Y, or --from-sim (not both)")
    if a.x is not None and a.y is None:
        raise SystemExit("zenav goal: give both X and Y")
    with _open_bus(a) as bus:
        goal = sim_goal(bus, a.ns, a.timeout) if a.from_sim else (a.x, a.y)
        gid = a.id if a.id is not None else int(time.time() * 1000) % 2**31
        print(f"[goal] ({goal[0]:.2f}, {goal[1]:.2f}) id {gid} on namespace {a.ns}")
        res = send_goal(bus, a.ns, goal, gid, wait=a.wait, timeout=a.timeout, console=sys.stdout)
    print(f"[goal] {res.state} after {res.wall_s:.1f} s ({res.distance:.2f} m to go)")
    if a.json:
        Path(a.json).write_text(json.dumps(res.to_dict(), indent=2))
    ok = res.state == "reached" if a.wait else res.state != "unacknowledged"
    return 0 if ok else 1


def _cmd_certs(a: argparse.Namespace) -> int:
    import dataclasses
    from pathlib import Path

    from zenav.certs import load_certs_config, make_certs

    cfg = load_certs_config()
    changes: dict[str, object] = {}
    if a.host:
        changes["hosts"] = [*cfg.hosts, *a.host]
    if a.identity:
        changes["identities"] = a.identity
    if a.days:
        changes["days"] = a.days
    cfg = dataclasses.replace(cfg, **changes)  # type: ignore[arg-type]
    out = Path(a.out) if a.out else None
    for f in make_certs(cfg, out, force=a.force):
        print(f"wrote {f}")
    print("copy ca.pem, robot.pem and robot.key to the robot's certs/ (never ca.key);")
    print("the laptop needs ca.pem, laptop.pem and laptop.key")
    return 0


def _cmd_trace(a: argparse.Namespace) -> int:
    from zenav.trace import TRACE_ENV, origins, read_traces, timeline, timeline_table

    d = Path(a.dir)
    traces = read_traces(d) if d.is_dir() else {}
    if not traces:
        raise ZenavError(
            f"{d}: no trace files (run the graph with {TRACE_ENV}={d} and stop it: each "
            "service writes its trace when it stops)"
        )
    try:
        origin = origins(traces, a.origin)
    except ValueError as e:
        raise ZenavError(f"{d}: {e}") from None
    if not origin:
        raise ZenavError(
            f"{d}: no traced service published {a.origin!r} (trace the sim or driver too, "
            f"or pick another --origin among: {', '.join(_published(traces))})"
        )
    ticks = set(sorted(origin)[a.skip :])
    print(f"{len(ticks)} ticks of {', '.join(sorted(traces))}\n")
    print("\n".join(timeline_table(timeline(traces, origin, ticks), a.origin)))
    return 0


def _published(traces: dict[str, list[Any]]) -> list[str]:
    return sorted({e[1] for evs in traces.values() for e in evs if e[0] == "pub"})


def _cmd_replay(a: argparse.Namespace) -> int:
    import signal
    import threading

    from zenav.viz.recorder import replay

    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    with _open_bus(a) as bus:
        n = replay(bus, a.file, rate=a.rate, keys=a.keys, stop=stop)
    print(f"replayed {n} messages from {a.file}")
    return 0


def _bus_args(s: argparse.ArgumentParser, zenoh: str | None, connect_help: str) -> None:
    """The options of a command that opens its own Zenoh session (``zenoh`` None: the command
    picks its config itself)."""
    s.add_argument("--ns", default="tb3", help="robot namespace (default tb3)")
    s.add_argument(
        "--zenoh",
        default=zenoh,
        help=f"Zenoh config (default {zenoh or 'that of ' + LAPTOP_GRAPH + ' nodes'})",
    )
    s.add_argument("--connect", action="append", metavar="EP", help=connect_help)
    s.add_argument(
        "--listen", action="append", metavar="EP", help="Zenoh endpoint to listen on (repeatable)"
    )


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="zenav",
        description="zenav: hierarchical RL navigation (sub-goal DQN + CPO motion policy + safety filter) as a Zenoh process graph.",
    )
    sub = p.add_subparsers(dest="cmd", required=True, metavar="COMMAND")

    s = sub.add_parser(
        "launch",
        help="start a process graph (launch/*.yaml)",
        description="Start the services of a graph as processes, wait for their liveliness tokens, show a status table, restart crashed services with backoff; Ctrl-C stops every child.",
    )
    s.add_argument("graph", help="graph file, e.g. launch/sim.yaml")
    s.add_argument("--only", nargs="+", metavar="ID", help="start only these nodes")
    s.add_argument(
        "--except", dest="exclude", nargs="+", metavar="ID", help="start all nodes but these"
    )
    s.add_argument(
        "--machine", help="start only the nodes with this machine tag (e.g. robot, laptop)"
    )
    s.add_argument(
        "--endpoint", help="Zenoh endpoint the launcher listens on (default: the graph's)"
    )
    s.add_argument(
        "--connect",
        action="append",
        metavar="EP",
        help="connect to this Zenoh endpoint (the other half of a split graph; default $ZENAV_CONNECT or the graph's connect); repeatable",
    )
    s.add_argument(
        "--listen",
        action="append",
        metavar="EP",
        help="listen here for the other half instead of the graph's listen; repeatable",
    )
    s.add_argument("--log-dir", help="per-service log files (default runs/logs/<graph>)")
    s.add_argument(
        "--status-every",
        type=float,
        default=5.0,
        metavar="S",
        help="status table period [s] (default 5)",
    )
    s.set_defaults(fn=_cmd_launch)

    s = sub.add_parser(
        "graph",
        help="validate a graph and print it",
        description="Validate a graph file (ids, files, configs, every input has a publisher) and print its nodes and edges.",
    )
    s.add_argument("graph")
    s.add_argument("--dot", action="store_true", help="print Graphviz DOT instead of text")
    s.set_defaults(fn=_cmd_graph)

    s = sub.add_parser(
        "scenario",
        help="list, check or draw scenarios",
        description="list: shipped scenarios; check NAME|FILE: validate; show NAME|FILE --out x.png: draw walls, furniture, tasks and routes.",
    )
    s.add_argument("action", choices=["list", "check", "show"])
    s.add_argument("target", nargs="?", help="shipped scenario name or scenario file")
    s.add_argument("--out", help="PNG to write (show)")
    s.set_defaults(fn=_cmd_scenario)

    s = sub.add_parser(
        "demo",
        help="navigate a robot through the launched graph",
        description="Launch the navigation graph in real time on a scenario, send the goal, show progress, write DIR/trajectory.png and DIR/result.json, stop the graph. Exit 0 when the goal was reached.",
    )
    s.add_argument(
        "--scenario", help="shipped name or scenario file (default from config/demo.yaml: home1)"
    )
    s.add_argument("--seed", type=int, help="episode seed")
    s.add_argument("--task", type=int, help="task index of the scenario")
    s.add_argument(
        "--backend", choices=["pybullet", "fast"], help="simulator backend (default pybullet)"
    )
    s.add_argument(
        "--headless", action="store_true", help="no window (pictures are written either way)"
    )
    s.add_argument(
        "--gif", action="store_true", help="also write DIR/trajectory.gif, an animation of the run"
    )
    s.add_argument("--out", default="out/demo", help="output folder (default out/demo)")
    s.add_argument("--config", default="config/demo.yaml", help="demo config (default %(default)s)")
    s.set_defaults(fn=_cmd_demo)

    s = sub.add_parser(
        "eval",
        help="evaluate a policy stack on seeded episodes (SR, SRN, CT, SPL, SNT)",
        description="Run seeded episodes in one process through the same cores the services use; per-episode records are appended as JSON lines (an interrupted run resumes); prints the paper's metrics.",
    )
    s.add_argument(
        "--scenario",
        required=True,
        help="shipped name, scenario file, or GENERATOR:SEED for generated maps, a new one "
        "per episode (procedural:4000000: episode i on map 4000000 + i of "
        "config/worlds/procedural.yaml; the trainers use seeds 0-511 and select on maps from "
        "1000000 and 2000000)",
    )
    s.add_argument(
        "--policy",
        default="dwa",
        choices=list(PRESET_HELP),
        help="stack preset: " + "; ".join(f"{k} = {v}" for k, v in PRESET_HELP.items()),
    )
    s.add_argument("--highlevel", help="sub-goal policy (overrides the preset)")
    s.add_argument("--lowlevel", help="motion policy (overrides the preset)")
    s.add_argument(
        "--highlevel-model",
        metavar="FILE",
        help="sub-goal model to run instead of the one config/highlevel.yaml names (ddqn only)",
    )
    s.add_argument(
        "--tie-margin",
        type=float,
        metavar="Q",
        help="ddqn: among sectors within Q of the best value, the local planner's nearest to "
        "the goal, instead of config/highlevel.yaml's tie_margin (0: the plain argmax)",
    )
    s.add_argument(
        "--lowlevel-model",
        metavar="FILE",
        help="motion model to run instead of the one config/lowlevel.yaml names for the "
        "learned policy (e.g. a kept candidate: models/lowlevel_cpo_indoor.safetensors)",
    )
    s.add_argument(
        "--crowd-model",
        metavar="FILE|none",
        help="crowd model of the learned policy's switch instead of the one config/lowlevel.yaml "
        "names (crowd:); none: no switch, the one model throughout",
    )
    s.add_argument("--episodes", type=int, default=100)
    s.add_argument("--seed", type=int, default=0, help="episode i uses seed SEED + i")
    s.add_argument("--task", type=int, help="fix the task index (default: drawn per episode)")
    s.add_argument("--peds", type=int, help="pedestrian count (default: the scenario's)")
    s.add_argument("--ped-speed", type=float, help="pedestrian desired speed [m/s]")
    s.add_argument("--backend", default="fast", choices=["fast", "pybullet"])
    s.add_argument(
        "--lidar-noise",
        type=float,
        metavar="STD",
        help="Gaussian range noise [m] on every beam (default: the sim config's, none); with "
        "it, episodes from one fixed start no longer repeat one trajectory",
    )
    s.add_argument(
        "--safety",
        default="off",
        choices=["on", "off"],
        help="the safety filter between controller and wheels (default off: the policies "
        "alone, as in the paper's tables; the default graph runs it, so 'on' is what a "
        "launched robot does)",
    )
    s.add_argument(
        "--watchdog",
        choices=["on", "off"],
        help="the learned low level's progress watchdog (DWA drives where the policy brings the "
        "robot no nearer its sub-goal) on or off, instead of as config/lowlevel.yaml has it "
        "(shipped: off)",
    )
    s.add_argument(
        "--graph",
        action="store_true",
        help="run the episodes through the launched process graph (lockstep) instead of in one process",
    )
    s.add_argument("--json", help="write the summary here (records beside it as .episodes.jsonl)")
    s.add_argument("--records", help="per-episode JSON lines file (default beside --json)")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.set_defaults(fn=_cmd_eval)

    for name, helptext in (
        ("record", "record zenav topics of a running graph to MCAP"),
        ("replay", "republish an MCAP recording"),
    ):
        s = sub.add_parser(
            name,
            help=helptext,
            description=helptext + " (Zenoh peer; connect to the graph's endpoint with --connect).",
        )
        if name == "record":
            s.add_argument("--out", required=True, help="MCAP file to write, e.g. run.mcap")
            s.add_argument(
                "--duration", type=float, help="stop after this many seconds (default: Ctrl-C)"
            )
        else:
            s.add_argument("file", help="MCAP file to replay")
            s.add_argument(
                "--rate",
                type=float,
                default=1.0,
                help="speed factor (0: as fast as possible; default 1: original timing)",
            )
        s.add_argument(
            "--keys", nargs="+", help="key expressions (default: every key of the namespace)"
        )
        _bus_args(s, "config/zenoh/local.json5", "Zenoh endpoint to connect to (repeatable)")
        s.set_defaults(fn=_cmd_record if name == "record" else _cmd_replay)

    s = sub.add_parser(
        "goal",
        help="send a navigation goal to a running graph and follow it",
        description="Publish a goal on zenav/<ns>/goal until the high-level planner acknowledges it; with --wait follow its nav/status until reached or failed. Connects, by default, where launch/laptop.yaml's nodes do.",
    )
    s.add_argument("x", type=float, nargs="?", help="goal x [m] in the map frame")
    s.add_argument("y", type=float, nargs="?", help="goal y [m]")
    s.add_argument(
        "--from-sim", action="store_true", help="use the goal of the sim's current episode"
    )
    s.add_argument("--id", type=int, help="goal id (default: from the clock)")
    s.add_argument("--wait", action="store_true", help="follow the goal until reached or failed")
    s.add_argument(
        "--timeout", type=float, default=300.0, help="give up after this many seconds (default 300)"
    )
    s.add_argument("--json", help="write the result here")
    _bus_args(
        s,
        None,
        f"Zenoh endpoint to connect to (default: the laptop router, {LAPTOP_GRAPH}'s endpoint)",
    )
    s.set_defaults(fn=_cmd_goal)

    s = sub.add_parser(
        "certs",
        help="make the TLS keys of a robot/laptop split (private CA)",
        description="Create a private CA and a key + certificate per identity (robot, laptop) for the split configs in config/zenoh/ (mutual TLS and access control). Defaults in config/certs.yaml; keys are written 0600.",
    )
    s.add_argument(
        "--out",
        help="folder (default certs/ in the project; the configs read $ZENAV_CERTS, else certs/)",
    )
    s.add_argument(
        "--host",
        action="append",
        metavar="NAME|IP",
        help="another name or address the robot is reached at (repeatable), e.g. 192.168.1.20",
    )
    s.add_argument(
        "--identity", action="append", metavar="CN", help="issue only these identities (repeatable)"
    )
    s.add_argument("--days", type=int, help="validity in days")
    s.add_argument("--force", action="store_true", help="replace existing identity files")
    s.set_defaults(fn=_cmd_certs)

    s = sub.add_parser(
        "train",
        help="train a learned policy (low level: CPO or PPO; high level: DDQN), run the ablations",
        description="Train on the fast backend with seeded procedural maps; logs a CSV and a curve, checkpoints, evaluates on held-out maps, and exports the best model with its metadata to models/.",
    )
    s.add_argument(
        "level",
        choices=["lowlevel", "highlevel", "ablation", "validate"],
        help="which policy; ablation: the paper's high-level ablations (config/train/ablation.yaml; finished runs are kept, interrupted ones resume); validate: compare sub-goal models (--models) with the A* oracle, the local planner and random sectors on fresh held-out episodes (config/train/validate.yaml)",
    )
    s.add_argument(
        "--algo",
        default="cpo",
        choices=["cpo", "ppo"],
        help="low level: cpo (the paper's, default) or ppo; the high level is always ddqn",
    )
    s.add_argument(
        "--config",
        nargs="+",
        help="training config (default config/train/lowlevel_<algo>.yaml or config/train/highlevel_trail.yaml, the shipped recipes); low level: several configs train side by side, one process and one core each (e.g. config/train/lowlevel_cpo.yaml config/train/lowlevel_cpo_berth.yaml, the shipped CPO pair), each logging to its run folder; validate: config/train/validate.yaml",
    )
    s.add_argument("--resume", action="store_true", help="continue from the run's checkpoint")
    s.add_argument("--steps", type=int, help="override total_steps")
    s.add_argument("--out", help="override the exported model path")
    s.add_argument("--run-dir", help="override the run folder (logs, checkpoints)")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.add_argument(
        "--models",
        nargs="+",
        help="validate: sub-goal model files (default: config/train/validate.yaml's, the "
        "shipped one and those before it)",
    )
    s.add_argument(
        "--episodes", type=int, help="validate: episodes (default config/train/validate.yaml)"
    )
    s.add_argument(
        "--seed",
        type=int,
        help="validate: first episode seed, apart from the trainer's (default "
        "config/train/validate.yaml)",
    )
    s.set_defaults(fn=_cmd_train)

    s = sub.add_parser(
        "models",
        help="model files: convert the earlier torch format",
        description="convert FILE.pt ...: rewrite model files of the earlier torch format as "
        ".safetensors beside them (same weights and metadata, noting the conversion), which "
        "the services load without torch.",
    )
    s.add_argument("action", choices=["convert"])
    s.add_argument("files", nargs="+", metavar="FILE.pt")
    s.set_defaults(fn=_cmd_models)

    s = sub.add_parser(
        "report",
        help="regenerate the paper's tables and path figures (docs/results.md)",
        description="Run the evaluation matrix of config/report.yaml (static scenes x stacks, the test site x pedestrian counts, the restaurant x speeds with and without the safety filter), resumably, and rewrite the report region of docs/results.md and the figures.",
    )
    s.add_argument("--episodes", type=int, help="episodes per cell (default: the config's, 100)")
    s.add_argument("--workers", type=int, default=1, help="parallel worker processes (default 1)")
    s.add_argument(
        "--scenario",
        help="a scenario file (or GENERATOR:SEED, generated maps): run the static stacks on "
        "it only",
    )
    s.add_argument(
        "--ray",
        metavar="ADDRESS",
        nargs="?",
        const="local",
        help="distribute cells as Ray tasks (an address; no value: a local Ray)",
    )
    s.add_argument("--config", default="config/report.yaml")
    s.add_argument("--no-figures", action="store_true", help="tables only")
    s.add_argument("--no-write", action="store_true", help="print, do not touch docs/results.md")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.set_defaults(fn=_cmd_report)

    s = sub.add_parser(
        "trace",
        help="line up a traced graph's messages tick by tick",
        description="Read the traces the services of a graph wrote (run it with ZENAV_TRACE=DIR, then stop it) and print, per message each service received or published, when it reached the process, when its handler began and ended, in ms after the tick's --origin topic was published (medians and p90).",
    )
    s.add_argument("dir", help="the directory ZENAV_TRACE named")
    s.add_argument(
        "--origin",
        default="scan",
        metavar="TOPIC",
        help="topic whose publication starts a tick (default scan: the sim's or driver's)",
    )
    s.add_argument(
        "--skip", type=int, default=0, metavar="N", help="leave out the first N ticks (warm-up)"
    )
    s.set_defaults(fn=_cmd_trace)

    s = sub.add_parser(
        "bench",
        help="run benchmarks, write docs/benchmarks.md",
        description="Measure the real code paths; results go to docs/benchmarks.md (machine, date, commit) and optionally JSON.",
    )
    s.add_argument(
        "which",
        nargs="?",
        default="all",
        choices=["sim", "safety", "latency", "split", "policy", "train", "all"],
    )
    s.add_argument("--json", metavar="OUT", help="write the figures as JSON")
    s.add_argument("--no-md", action="store_true", help="do not touch docs/benchmarks.md")
    s.set_defaults(fn=_cmd_bench)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.fn(args) or 0)
    except ZenavError as e:
        print(f"zenav {args.cmd}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
