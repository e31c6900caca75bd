"""Networks of the learned low-level policy and the model file format.

Actor: 3 fully connected layers (paper: "3 fully connected layers -> (v, w)"), tanh hidden
units, a Gaussian over the normalized action a in R^2 with a state-independent log std; the
command is clip(a, -1, 1) mapped onto the policy's speed range (:func:`to_command`).
Critics (reward and cost) have the same body and one output.

A model file (``.pt``) holds ``{"state_dict": ..., "meta": {...}}``; a JSON twin beside it
carries the same metadata for people. ``meta["spec"]`` is the observation layout the weights
were trained for and ``meta["net"]`` their sizes: :func:`load_actor` compares both with what
the loading config implies and refuses a mismatch, naming the fields.
"""

from __future__ import annotations

import dataclasses
import json
import os
import tempfile
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import torch
from torch import nn

from zenav.errors import ModelError
from zenav.policy.features import FeatureSpec, MoverTest, to_command

__all__ = ["Actor", "Critic", "NumpyMLP", "load_actor", "save_model", "to_command"]


def mlp(sizes: list[int]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            layers.append(nn.Tanh())
    return nn.Sequential(*layers)


class Actor(nn.Module):
    def __init__(self, obs_dim: int, hidden: list[int], log_std: float) -> None:
        super().__init__()
        self.net = mlp([obs_dim, *hidden, 2])
        last = self.net[-1]
        assert isinstance(last, nn.Linear)
        nn.init.uniform_(last.weight, -1e-3, 1e-3)
        nn.init.zeros_(last.bias)
        self.log_std = nn.Parameter(torch.full((2,), float(log_std)))

    def dist(self, obs: torch.Tensor) -> torch.distributions.Normal:
        return torch.distributions.Normal(self.net(obs), self.log_std.exp())

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net(obs)


class NumpyMLP:
    """The forward pass of a trained :func:`mlp` in numpy, for deployment: the same float32
    arithmetic as torch's (to rounding), a handful of calls instead of torch's dispatcher. A
    controller waking at the lidar rate runs each call with cold caches, where the torch actor
    costs about three times the numpy one (``zenav bench policy``)."""

    def __init__(self, net: nn.Sequential) -> None:
        self.layers: list[tuple[np.ndarray, np.ndarray, bool]] = []
        mods = list(net)
        for i, m in enumerate(mods):
            if isinstance(m, nn.Linear):
                tanh = i + 1 < len(mods) and isinstance(mods[i + 1], nn.Tanh)
                w = m.weight.detach().numpy().T.astype(np.float32, order="C")
                self.layers.append((w, m.bias.detach().numpy().astype(np.float32), tanh))
            elif not isinstance(m, nn.Tanh):
                raise TypeError(f"NumpyMLP: unsupported layer {type(m).__name__}")

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """float32[N, in] -> float32[N, out]."""
        h = np.asarray(x, np.float32)
        for w, b, tanh in self.layers:
            h = h @ w
            h += b
            if tanh:
                np.tanh(h, out=h)
        return h


class Critic(nn.Module):
    def __init__(self, obs_dim: int, hidden: list[int]) -> None:
        super().__init__()
        self.net = mlp([obs_dim, *hidden, 1])

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net(obs).squeeze(-1)


def write_json_atomic(path: Path, data: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    os.chmod(tmp, 0o644)  # mkstemp makes it private; metadata is for everyone to read
    with os.fdopen(fd, "w") as f:
        json.dump(data, f, indent=2, sort_keys=True)
        f.write("\n")
    os.replace(tmp, path)


def save_model(path: Path, module: nn.Module, meta: dict[str, Any]) -> None:
    """Write ``path`` (.pt) and its JSON twin atomically (a crash leaves the old files)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save({"state_dict": module.state_dict(), "meta": meta}, tmp)
    os.replace(tmp, path)
    write_json_atomic(path.with_suffix(".json"), meta)


def read_model(path: Path) -> tuple[dict[str, torch.Tensor], dict[str, Any]]:
    """(state_dict, meta) of a model file; any problem reading it is a :class:`ModelError`."""
    if not path.exists():
        raise ModelError(f"{path}: no such model file (train one with `zenav train`)")
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # torch raises many kinds here
        raise ModelError(f"{path}: not a readable model file ({e})") from e
    if not isinstance(blob, dict) or "state_dict" not in blob or "meta" not in blob:
        raise ModelError(f"{path}: not a zenav model file (needs state_dict and meta)")
    return blob["state_dict"], blob["meta"]


def check_meta(path: Path, meta: dict[str, Any], key: str, expected: dict[str, Any]) -> None:
    got = meta.get(key)
    if not isinstance(got, dict):
        raise ModelError(f"{path}: metadata has no {key!r}")
    diff = [
        f"{k}: model {got.get(k)!r}, config {v!r}" for k, v in expected.items() if got.get(k) != v
    ]
    if diff:
        raise ModelError(f"{path}: model does not match the config ({key}): " + "; ".join(diff))


def read_actor(
    path: Path, spec: FeatureSpec, hidden: list[int], algo: str = ""
) -> tuple[Actor, dict[str, Any]]:
    """An actor and its metadata, checked to be trained for this observation layout and
    network (and ``algo`` when given)."""
    state, meta = read_model(path)
    return _checked_actor(path, state, meta, spec, hidden, algo), meta


def read_deployed_actor(
    path: Path, spec: FeatureSpec, hidden: list[int], algo: str = ""
) -> tuple[Actor, FeatureSpec]:
    """An actor and the layout it reads: ``spec`` (what the config fixes) with the mover flags
    and their test that the model was trained with, by its metadata; checked as
    :func:`read_actor` checks. The file is read once."""
    state, meta = read_model(path)
    spec = _with_model_movers(path, meta, spec)
    return _checked_actor(path, state, meta, spec, hidden, algo), spec


def _with_model_movers(path: Path, meta: dict[str, Any], spec: FeatureSpec) -> FeatureSpec:
    got = meta.get("spec")
    if not isinstance(got, dict) or not got.get("movers"):
        return dataclasses.replace(spec, movers=False)
    try:
        test = MoverTest(
            int(got["mover_lag"]),
            float(got["mover_margin"]),
            int(got["mover_run"]),
            float(got["mover_distance"]),
        )
    except (KeyError, TypeError, ValueError) as e:
        raise ModelError(f"{path}: metadata spec has mover flags but no valid test ({e})") from e
    return dataclasses.replace(spec, movers=True, **test.fields())


def _checked_actor(
    path: Path,
    state: dict[str, torch.Tensor],
    meta: dict[str, Any],
    spec: FeatureSpec,
    hidden: list[int],
    algo: str,
) -> Actor:
    got = dict(meta.get("spec") or {})
    if got and "movers" not in got:  # a model from before the mover flags has none
        got.update(movers=False, **MoverTest().fields())
    check_meta(path, {**meta, "spec": got}, "spec", dataclasses.asdict(spec))
    check_meta(path, meta, "net", {"hidden": list(hidden)})
    if algo and meta.get("algo") != algo:
        raise ModelError(f"{path}: trained with {meta.get('algo')!r}, config asks for {algo!r}")
    return load_weights(path, Actor(spec.obs_dim, hidden, 0.0), state)


def load_actor(path: Path, spec: FeatureSpec, hidden: list[int], algo: str = "") -> Actor:
    """Load an actor and check it was trained for this observation layout and network."""
    return read_actor(path, spec, hidden, algo)[0]


M = TypeVar("M", bound=nn.Module)


def load_weights(path: Path, module: M, state: dict[str, torch.Tensor]) -> M:
    """``module`` with ``state`` loaded, finite and in eval mode, or a :class:`ModelError`."""
    try:
        module.load_state_dict(state)
    except RuntimeError as e:
        raise ModelError(f"{path}: weights do not fit the network: {e}") from e
    for name, p in module.state_dict().items():
        if not torch.isfinite(p).all():
            raise ModelError(f"{path}: parameter {name} holds NaN or inf")
    module.eval()
    return module
