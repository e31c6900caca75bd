"""The ``zenav`` command line."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

from zenav.errors import ZenavError


def _cmd_launch(a: argparse.Namespace) -> int:
    from zenav.launch.graph import load_graph
    from zenav.launch.runner import Launcher, run_foreground

    g = load_graph(a.graph)
    nodes = g.select(a.only, a.exclude, a.machine)
    launcher = Launcher(g, nodes, log_dir=a.log_dir, connect=a.connect, endpoint=a.endpoint)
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
                f"{n:<12} {sc.bounds[2] - sc.bounds[0]:.0f} x {sc.bounds[3] - sc.bounds[1]:.0f} m, {len(sc.tasks)} tasks, {sc.pedestrians.count} pedestrians"
            )
        return 0
    if not a.target:
        raise ZenavError("scenario show/check needs NAME or FILE")
    sc = load_scenario(a.target)
    if a.action == "check":
        g = sc.geometry()
        print(
            f"{sc.source}: ok ({len(g.segments)} segments, {len(g.circles)} cylinders, {len(sc.tasks)} tasks, {sc.pedestrians.count} pedestrians)"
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
        help="also connect to this Zenoh endpoint (the other half of a split graph); repeatable",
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
        "bench",
        help="run benchmarks, write docs/benchmarks.md",
        description="Measure the real code paths; results go to docs/benchmarks.md (machine, date, commit) and optionally JSON.",
    )
    s.add_argument("which", nargs="?", default="all", choices=["sim", "all"])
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
