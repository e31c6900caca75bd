"""Config and graph files: bad ones are refused with the file and the field named."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pytest

from zenav.config import from_dict, load
from zenav.errors import ConfigError, DecodeError, GraphError
from zenav.launch.graph import describe, load_graph


@dataclass(frozen=True)
class Inner:
    gain: float = 1.0
    mode: str = "a"


@dataclass(frozen=True)
class Outer:
    name: str
    rate: float = 10.0
    steps: int = 5
    limits: tuple[float, float] = (0.0, 1.0)
    inner: Inner = field(default_factory=Inner)


def test_config_loads_and_converts(tmp_path: Path) -> None:
    p = tmp_path / "c.yaml"
    p.write_text("name: x\nrate: 5\nlimits: [1, 2]\ninner: {gain: 2.5}\n")
    c = load(Outer, p)
    assert c == Outer(name="x", rate=5.0, limits=(1.0, 2.0), inner=Inner(gain=2.5))


def test_config_base_is_overridden_key_by_key(tmp_path: Path) -> None:
    """``base:`` names the file a variant changes: its keys override the base's, nested
    mappings merge key by key, and a base may have a base of its own."""
    (tmp_path / "a.yaml").write_text(
        "name: a\nrate: 5\nlimits: [1, 2]\ninner: {gain: 2.5, mode: b}\n"
    )
    (tmp_path / "b.yaml").write_text(f"base: {tmp_path / 'a.yaml'}\nsteps: 7\ninner: {{gain: 3}}\n")
    (tmp_path / "c.yaml").write_text(f"base: {tmp_path / 'b.yaml'}\nname: c\n")
    assert load(Outer, tmp_path / "c.yaml") == Outer(
        name="c", rate=5.0, steps=7, limits=(1.0, 2.0), inner=Inner(gain=3.0, mode="b")
    )


@pytest.mark.parametrize(
    "files,reason",
    [
        ({"c.yaml": "base: {d}/c.yaml\nname: x\n"}, "comes back"),
        ({"c.yaml": "base: {d}/a.yaml\n", "a.yaml": "base: {d}/c.yaml\n"}, "comes back"),
        ({"c.yaml": "base: 3\nname: x\n"}, "config file path"),
        ({"c.yaml": "base: {d}/missing.yaml\nname: x\n"}, "cannot read"),
        ({"c.yaml": "base: {d}/a.yaml\nname: x\n", "a.yaml": "[1, 2]\n"}, "not a mapping"),
    ],
)
def test_config_base_errors_name_the_file(tmp_path: Path, files: dict[str, str], reason: str):
    for name, text in files.items():
        (tmp_path / name).write_text(text.format(d=tmp_path))
    with pytest.raises(ConfigError, match=reason):
        load(Outer, tmp_path / "c.yaml")


@pytest.mark.parametrize(
    "text,fld,reason",
    [
        ("name: x\nrat: 5\n", "rat", "unknown key"),
        ("rate: 5\n", "name", "required"),
        ("name: x\nsteps: 2.5\n", "steps", "integer"),
        ("name: x\nrate: fast\n", "rate", "number"),
        ("name: x\nlimits: [1]\n", "limits", "2 items"),
        ("name: x\ninner: {gain: 1, bogus: 2}\n", "inner.bogus", "unknown key"),
        ("name: x\nrate: .nan\n", "rate", "finite"),
        ("name: [unclosed\n", "", "YAML"),
    ],
)
def test_config_errors_name_file_and_field(
    tmp_path: Path, text: str, fld: str, reason: str
) -> None:
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError) as e:
        load(Outer, p)
    assert e.value.source == str(p)
    assert e.value.field == fld
    assert reason in e.value.reason
    assert str(p) in str(e.value)


def test_from_dict_refuses_non_mapping() -> None:
    with pytest.raises(ConfigError, match="mapping"):
        from_dict(Outer, [1, 2], "src")


def _sim_config(tmp_path: Path) -> Path:
    c = tmp_path / "sim.yaml"
    c.write_text("backend: fast\nscenario: home1\n")
    return c


def _graph(tmp_path: Path, body: str) -> Path:
    g = tmp_path / "g.yaml"
    g.write_text(body)
    return g


def test_shipped_graphs_validate() -> None:
    for g in sorted(Path("launch").glob("*.yaml")):
        graph = load_graph(g)
        assert graph.nodes and describe(graph)


def test_graph_refuses_duplicate_ids(tmp_path: Path) -> None:
    c = _sim_config(tmp_path)
    g = _graph(
        tmp_path,
        f"name: t\nexternal: [cmd/safe]\nnodes:\n  - {{id: a, service: sim, config: {c}}}\n  - {{id: a, service: sim, config: {c}}}\n",
    )
    with pytest.raises(GraphError) as e:
        load_graph(g)
    assert (
        e.value.field == "nodes[1].id" and "duplicate" in e.value.reason and str(g) in str(e.value)
    )


def test_graph_refuses_a_stop_timeout_within_the_services_grace(tmp_path: Path) -> None:
    """A launcher that kills before a hung service's own forced exit would lose its log's
    stacks and its trace."""
    c = _sim_config(tmp_path)
    g = _graph(
        tmp_path,
        f"name: t\nstop_timeout_s: 2.0\nexternal: [cmd/safe]\nnodes:\n  - {{id: a, service: sim, config: {c}}}\n",
    )
    with pytest.raises(GraphError) as e:
        load_graph(g)
    assert e.value.field == "stop_timeout_s" and "grace" in e.value.reason


def test_graph_composed_process_must_agree(tmp_path: Path) -> None:
    """Nodes sharing a ``process`` run in one OS process: they must agree on where and how it
    runs, and a process named after a node must be that node's own."""
    c = _sim_config(tmp_path)
    head = "name: t\nexternal: [cmd/safe]\nnodes:\n"
    ok = load_graph(
        _graph(
            tmp_path,
            head
            + f"  - {{id: a, service: sim, config: {c}, process: p}}\n"
            + f"  - {{id: b, service: sim, config: {c}, process: p}}\n",
        )
    )
    assert [n.unit for n in ok.nodes] == ["p", "p"] and "process=p" in describe(ok)
    with pytest.raises(GraphError) as e:
        load_graph(
            _graph(
                tmp_path,
                head
                + f"  - {{id: a, service: sim, config: {c}, process: p}}\n"
                + f"  - {{id: b, service: sim, config: {c}, process: p, machine: robot}}\n",
            )
        )
    assert e.value.field == "nodes[b].machine" and "same process 'p'" in e.value.reason
    with pytest.raises(GraphError) as e:
        load_graph(
            _graph(
                tmp_path,
                head
                + f"  - {{id: a, service: sim, config: {c}, process: q}}\n"
                + f"  - {{id: b, service: sim, config: {c}, process: a}}\n",
            )
        )
    assert e.value.field == "nodes[b].process" and "another node's id" in e.value.reason


def test_graph_refuses_unfed_input(tmp_path: Path) -> None:
    c = _sim_config(tmp_path)
    g = _graph(tmp_path, f"name: t\nnodes:\n  - {{id: sim, service: sim, config: {c}}}\n")
    with pytest.raises(GraphError) as e:
        load_graph(g)
    assert e.value.field == "nodes[sim]" and "cmd/safe" in e.value.reason


def test_graph_refuses_unknown_service_missing_file_and_bad_key(tmp_path: Path) -> None:
    c = _sim_config(tmp_path)
    with pytest.raises(GraphError, match=r"nodes\[x\]\.service.*unknown service"):
        load_graph(_graph(tmp_path, "name: t\nnodes:\n  - {id: x, service: nosuch}\n"))
    with pytest.raises(GraphError, match=r"nodes\[sim\]\.config.*not found"):
        load_graph(
            _graph(
                tmp_path,
                "name: t\nexternal: [cmd/safe]\nnodes:\n  - {id: sim, service: sim, config: /nonexistent.yaml}\n",
            )
        )
    with pytest.raises(GraphError, match=r"nodes\[0\]\.restart\.polcy.*unknown key"):
        load_graph(
            _graph(
                tmp_path,
                f"name: t\nnodes:\n  - {{id: sim, service: sim, config: {c}, restart: {{polcy: never}}}}\n",
            )
        )


def test_graph_refuses_bad_service_config(tmp_path: Path) -> None:
    c = tmp_path / "sim.yaml"
    c.write_text("backend: warp\n")
    with pytest.raises(GraphError) as e:
        load_graph(
            _graph(
                tmp_path,
                f"name: t\nexternal: [cmd/safe]\nnodes:\n  - {{id: sim, service: sim, config: {c}}}\n",
            )
        )
    assert "backend" in str(e.value) and str(c) in str(e.value)


@pytest.mark.parametrize(
    "err",
    [
        ConfigError("config/x.yaml", "rate", "must be positive"),
        GraphError("launch/x.yaml", "nodes", "duplicate id"),
        DecodeError("ranges", "not finite", "Scan"),
    ],
)
def test_errors_survive_a_process_boundary(err: Exception) -> None:
    """A report worker's error reaches the parent as itself (a pool that cannot unpickle it
    breaks with an unrelated TypeError instead of naming the file and field)."""
    import pickle

    back = pickle.loads(pickle.dumps(err))
    assert type(back) is type(err) and str(back) == str(err)
    assert vars(back) == vars(err)
