"""Declarative process graphs (``launch/*.yaml``) and their validation.

A graph names its nodes (id, service, config file, Zenoh config, machine tag, restart policy,
environment). Validation is done before anything starts, like ``dora validate``: ids unique,
files present, each node's config valid for its service, and every input topic published by some
node of the graph or listed under ``external``.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from zenav import keys
from zenav.config import from_dict, project_path, read_yaml
from zenav.errors import ConfigError, GraphError


@dataclass(frozen=True)
class Restart:
    """Restart policy of a node.

    policy: "never", "on-failure" (non-zero exit) or "always".
    max_restarts: give up after this many restarts.
    backoff_s: first delay before a restart [s]; doubled each time up to backoff_max_s.
    """

    policy: Literal["never", "on-failure", "always"] = "on-failure"
    max_restarts: int = 5
    backoff_s: float = 0.5
    backoff_max_s: float = 8.0

    def validate(self) -> None:
        if self.max_restarts < 0 or self.backoff_s <= 0 or self.backoff_max_s < self.backoff_s:
            raise ValueError("restart: need max_restarts >= 0 and 0 < backoff_s <= backoff_max_s")


@dataclass(frozen=True)
class Node:
    """One service of a graph. ``process``: nodes that name the same process run composed in
    one OS process on one Zenoh session (they must agree on machine, zenoh, restart and env);
    empty: a process of its own."""

    id: str
    service: str
    config: str = ""
    zenoh: str = ""
    machine: str = "local"
    restart: Restart = field(default_factory=Restart)
    env: dict[str, str] = field(default_factory=dict)
    args: list[str] = field(default_factory=list)
    process: str = ""

    @property
    def unit(self) -> str:
        """The name of the OS process this node runs in."""
        return self.process or self.id


def processes(nodes: list[Node]) -> dict[str, list[Node]]:
    """The nodes grouped by the OS process they run in, in graph order."""
    out: dict[str, list[Node]] = {}
    for n in nodes:
        out.setdefault(n.unit, []).append(n)
    return out


@dataclass(frozen=True)
class Graph:
    """A process graph.

    namespace: robot namespace of every node. endpoint: the Zenoh endpoint the launcher listens
    on and every node connects to (port 0 = pick a free one). zenoh: default Zenoh config.
    router: for one half of a split deployment, the Zenoh config of the launcher's own session,
    which then routes for its nodes (they connect to ``endpoint`` only) and links to the other
    half; empty: the launcher is one more peer. listen: further endpoints the launcher listens
    on (where the other half connects). connect: endpoints of the other half the launcher
    connects to (``$ZENAV_CONNECT``, comma-separated, or ``zenav launch --connect`` replace
    them). external: topics fed from outside the graph (user goals, a real robot's sensors).
    ready_timeout_s: how long to wait for every liveliness token.
    stop_timeout_s: how long a child gets after SIGTERM before SIGKILL (more than a service's
    own shutdown grace, ``zenav.node.SHUTDOWN_GRACE_S``, after which a hung one exits itself).
    """

    name: str
    nodes: list[Node]
    namespace: str = keys.DEFAULT_NS
    endpoint: str = "tcp/127.0.0.1:0"
    zenoh: str = "config/zenoh/local.json5"
    router: str = ""
    listen: list[str] = field(default_factory=list)
    connect: list[str] = field(default_factory=list)
    external: list[str] = field(default_factory=list)
    ready_timeout_s: float = 60.0
    stop_timeout_s: float = 5.0
    source: str = ""

    def node(self, node_id: str) -> Node:
        for n in self.nodes:
            if n.id == node_id:
                return n
        raise KeyError(node_id)

    def machines(self) -> list[str]:
        return sorted({n.machine for n in self.nodes})

    def select(
        self,
        only: list[str] | None = None,
        exclude: list[str] | None = None,
        machine: str | None = None,
    ) -> list[Node]:
        """Nodes to start: by id (``only`` / ``exclude``) and machine tag."""
        ids = {n.id for n in self.nodes}
        for i in [*(only or []), *(exclude or [])]:
            if i not in ids:
                raise GraphError(self.source, "nodes", f"no node with id {i!r}")
        if machine is not None and machine not in self.machines():
            raise GraphError(self.source, "machine", f"no node tagged {machine!r}")
        out = []
        for n in self.nodes:
            if only and n.id not in only:
                continue
            if exclude and n.id in exclude:
                continue
            if machine is not None and n.machine != machine:
                continue
            out.append(n)
        return out


def service_class(name: str) -> Any:
    """The Service class of ``services.<name>`` (its module's ``SERVICE``)."""
    try:
        mod = importlib.import_module(f"services.{name}")
    except ModuleNotFoundError as e:
        if e.name and e.name.startswith("services"):
            raise KeyError(name) from None
        raise
    return mod.SERVICE


@dataclass(frozen=True)
class NodeIO:
    """The topics a node subscribes and publishes, resolved from its config."""

    inputs: list[str]
    outputs: list[str]
    queryables: list[str]


def node_config(node: Node, source: str = "") -> tuple[Any, Any]:
    """(The node's Service class, its config as the node runs it: its file with its ``--set``
    arguments); raises GraphError/ConfigError."""
    from zenav.node import load_service_config

    try:
        cls = service_class(node.service)
    except KeyError:
        raise GraphError(
            source, f"nodes[{node.id}].service", f"unknown service {node.service!r}"
        ) from None
    cfg_path = node.config or f"config/services/{node.service}.yaml"
    if not project_path(cfg_path).exists():
        raise GraphError(source, f"nodes[{node.id}].config", f"file not found: {cfg_path}")
    return cls, load_service_config(cls, project_path(cfg_path), _sets(node.args))


def node_io(node: Node, source: str = "") -> NodeIO:
    """Resolve a node's ports by loading its config (raises GraphError/ConfigError)."""
    cls, cfg = node_config(node, source)
    ins, outs = cls.ports(cfg)
    return NodeIO(
        inputs=[i.topic for i in ins if not i.query and not i.absolute],
        outputs=[o.topic for o in outs if not o.absolute],
        queryables=[i.topic for i in ins if i.query],
    )


def _sets(args: list[str]) -> list[str]:
    out = []
    for i, a in enumerate(args):
        if a == "--set" and i + 1 < len(args):
            out.append(args[i + 1])
        elif a.startswith("--set="):
            out.append(a.split("=", 1)[1])
    return out


def load_graph(path: str | Path) -> Graph:
    """Load and validate a graph file. Raises GraphError naming the file and field."""
    src = str(path)
    data = read_yaml(path, GraphError)
    if isinstance(data, dict):
        data = {**data, "source": src}
    g = from_dict(Graph, data, src, "", GraphError)
    validate(g)
    return g


def validate(g: Graph) -> dict[str, NodeIO]:
    """Check a graph; return each node's resolved ports."""
    src = g.source
    try:
        keys.check_ns(g.namespace)
    except ValueError as e:
        raise GraphError(src, "namespace", str(e)) from None
    if not g.nodes:
        raise GraphError(src, "nodes", "a graph needs at least one node")
    from zenav.node import SHUTDOWN_GRACE_S

    if g.stop_timeout_s <= SHUTDOWN_GRACE_S:  # a hung child must get to exit by itself first
        raise GraphError(
            src,
            "stop_timeout_s",
            f"{g.stop_timeout_s} s must exceed a service's own shutdown grace ({SHUTDOWN_GRACE_S} s)",
        )
    seen: set[str] = set()
    for i, n in enumerate(g.nodes):
        if n.id in seen:
            raise GraphError(src, f"nodes[{i}].id", f"duplicate id {n.id!r}")
        if not keys._NS_RE.match(n.id):
            raise GraphError(src, f"nodes[{i}].id", f"invalid id {n.id!r}")
        seen.add(n.id)
        for fld in ("zenoh",):
            v = getattr(n, fld)
            if v and not project_path(v).exists():
                raise GraphError(src, f"nodes[{n.id}].{fld}", f"file not found: {v}")
    for unit, members in processes(g.nodes).items():
        if unit in seen and unit not in {n.id for n in members}:
            raise GraphError(
                src, f"nodes[{members[0].id}].process", f"{unit!r} is another node's id"
            )
        for n in members[1:]:
            for fld in ("machine", "zenoh", "restart", "env"):
                if getattr(n, fld) != getattr(members[0], fld):
                    raise GraphError(
                        src,
                        f"nodes[{n.id}].{fld}",
                        f"differs from {members[0].id}'s, which runs in the same process {unit!r}",
                    )
    for fld in ("zenoh", "router"):
        v = getattr(g, fld)
        if v and not project_path(v).exists():
            raise GraphError(src, fld, f"file not found: {v}")
    ios: dict[str, NodeIO] = {}
    for n in g.nodes:
        try:
            ios[n.id] = node_io(n, src)
        except GraphError:
            raise
        except ConfigError as e:
            raise GraphError(src, f"nodes[{n.id}].config", str(e)) from None
    published = {t for io in ios.values() for t in io.outputs} | set(g.external)
    for nid, io in ios.items():
        for t in io.inputs:
            if t not in published:
                raise GraphError(
                    src,
                    f"nodes[{nid}]",
                    f"input {t!r} has no publisher in the graph and is not listed in external",
                )
    return ios


def describe(g: Graph, ios: dict[str, NodeIO] | None = None) -> str:
    """A text picture of the graph: nodes with their machine, inputs and outputs, and edges."""
    ios = ios or validate(g)
    lines = [f"graph {g.name}  (namespace {g.namespace}, endpoint {g.endpoint})", ""]
    width = max(len(n.id) for n in g.nodes)
    for n in g.nodes:
        io = ios[n.id]
        lines.append(
            f"  {n.id:<{width}}  service={n.service} machine={n.machine} restart={n.restart.policy}"
            + (f" process={n.process}" if n.process else "")
        )
        for t in io.inputs:
            src = [m for m, o in ios.items() if t in o.outputs] or ["external"]
            lines.append(f"  {'':<{width}}    <- {t}  (from {', '.join(src)})")
        for t in io.outputs:
            dst = [m for m, o in ios.items() if t in o.inputs]
            lines.append(f"  {'':<{width}}    -> {t}" + (f"  (to {', '.join(dst)})" if dst else ""))
        for t in io.queryables:
            lines.append(f"  {'':<{width}}    ?? {t}  (queryable)")
    lines.append("")
    lines.append("edges:")
    for m, o in ios.items():
        for t in o.outputs:
            for d, i in ios.items():
                if t in i.inputs:
                    lines.append(f"  {m} --{t}--> {d}")
    for t in g.external:
        for d, i in ios.items():
            if t in i.inputs:
                lines.append(f"  (external) --{t}--> {d}")
    return "\n".join(lines)


def to_dot(g: Graph, ios: dict[str, NodeIO] | None = None) -> str:
    """Graphviz DOT of the graph (render with ``dot -Tpng``)."""
    ios = ios or validate(g)
    out = [f'digraph "{g.name}" {{', "  rankdir=LR; node [shape=box];"]
    for n in g.nodes:
        out.append(f'  "{n.id}" [label="{n.id}\\n({n.service}, {n.machine})"];')
    for m, o in ios.items():
        for t in o.outputs:
            for d, i in ios.items():
                if t in i.inputs:
                    out.append(f'  "{m}" -> "{d}" [label="{t}"];')
    out.append("}")
    return "\n".join(out)
