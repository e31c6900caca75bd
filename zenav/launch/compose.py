"""A composed process: several services of a graph in one process, on one Zenoh session.

The launcher starts one of these for the nodes of a graph that name the same ``process``
(like a ROS 2 component container). Each service keeps its own config, liveliness token, status
and topics; their messages to one another are delivered inside the shared session (no socket,
no other process woken), and one thread runs every handler and timer, so no handler ever runs
beside another. Anything outside the process sees the same key expressions as before.

Usage (the launcher builds this line)::

    python -m zenav.launch.compose --zenoh config/zenoh/local.json5 --connect tcp/127.0.0.1:7447 \\
        --ns tb3 --node '{"id": "perception", "service": "perception", "argv": []}' --node ...

``argv`` holds the node's own service arguments (``--config``, ``--set``, ``--log-level``).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from typing import Any

from zenav import keys


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m zenav.launch.compose",
        description="Run several zenav services in one process on one Zenoh session.",
    )
    p.add_argument(
        "--node",
        action="append",
        required=True,
        metavar="JSON",
        help='one service: {"id": ..., "service": ..., "argv": [...]} (repeatable)',
    )
    p.add_argument("--zenoh", default="config/zenoh/local.json5", help="Zenoh config json5")
    p.add_argument("--connect", action="append", help="Zenoh endpoint to connect to (repeatable)")
    p.add_argument("--listen", action="append", help="Zenoh endpoint to listen on (repeatable)")
    p.add_argument("--ns", default=os.environ.get("ZENAV_NS", keys.DEFAULT_NS), help="namespace")
    p.add_argument("--watch-parent", type=int, default=0, metavar="PID", help="exit with PID")
    p.add_argument("--log-level", default="INFO", help="logging level (default: %(default)s)")
    return p


def node_specs(nodes: Sequence[str]) -> list[tuple[Any, argparse.Namespace]]:
    """(service class, its parsed arguments) for each ``--node`` JSON; a clear error otherwise."""
    from zenav.launch.graph import service_class
    from zenav.node import _parser

    out = []
    for text in nodes:
        try:
            spec = json.loads(text)
            nid, service, argv = spec["id"], spec["service"], list(spec.get("argv", []))
        except (ValueError, KeyError, TypeError) as e:
            raise SystemExit(
                f"--node {text!r}: need a JSON object with id, service, argv ({e})"
            ) from None
        try:
            cls = service_class(service)
        except KeyError:
            raise SystemExit(f"--node {nid}: unknown service {service!r}") from None
        out.append((cls, _parser(cls).parse_args([*argv, "--name", nid])))
    ids = [a.name for _, a in out]
    if len(set(ids)) != len(ids):
        raise SystemExit(f"--node: duplicate ids in {ids}")
    return out


def main(argv: Sequence[str] | None = None) -> int:
    from zenav.node import serve

    args = parser().parse_args(argv)
    return serve(node_specs(args.node), args)


if __name__ == "__main__":
    sys.exit(main())
