"""Networks of the learned low-level policy, in torch (training; deployment runs them in
numpy: :mod:`zenav.policy.modelfile`).

Actor: 3 fully connected layers (paper: "3 fully connected layers -> (v, w)"), tanh hidden
units, a Gaussian over the normalized action a in R^2 with a state-independent log std; the
command is clip(a, -1, 1) mapped onto the policy's speed range (:func:`to_command`).
Critics (reward and cost) have the same body and one output.

Model files (weights and metadata, checked on load) are :mod:`zenav.policy.modelfile`'s;
:func:`save_model` and :func:`load_actor` go between them and these modules.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import torch
from torch import nn

from zenav.errors import ModelError
from zenav.policy.features import FeatureSpec, to_command
from zenav.policy.modelfile import check_actor_meta, read_model, write_model

__all__ = ["Actor", "Critic", "load_actor", "save_model", "to_command"]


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


class Critic(nn.Module):
    def __init__(self, obs_dim: int, hidden: list[int]) -> None:
        super().__init__()
        self.net = mlp([obs_dim, *hidden, 1])

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net(obs).squeeze(-1)


def state_arrays(module: nn.Module) -> dict[str, np.ndarray]:
    """A module's parameters and buffers as numpy arrays, by their state-dict names."""
    return {k: v.detach().cpu().numpy() for k, v in module.state_dict().items()}


def save_model(path: Path, module: nn.Module, meta: dict[str, Any]) -> None:
    """Write ``module``'s weights with ``meta`` as a model file (.safetensors, with its JSON
    twin), atomically: :func:`zenav.policy.modelfile.write_model`."""
    write_model(path, state_arrays(module), meta)


def read_actor(
    path: Path, spec: FeatureSpec, hidden: list[int], algo: str = ""
) -> tuple[Actor, dict[str, Any]]:
    """An actor (torch, for training) and its metadata, checked to be trained for this
    observation layout and network (and ``algo`` when given)."""
    state, meta = read_model(path)
    check_actor_meta(path, meta, spec, hidden, algo)
    return load_weights(path, Actor(spec.obs_dim, hidden, 0.0), state), meta


def load_actor(path: Path, spec: FeatureSpec, hidden: list[int], algo: str = "") -> Actor:
    """Load an actor and check it was trained for this observation layout and network."""
    return read_actor(path, spec, hidden, algo)[0]


M = TypeVar("M", bound=nn.Module)


def load_weights(path: Path, module: M, state: Mapping[str, np.ndarray]) -> M:
    """``module`` with ``state`` loaded, finite and in eval mode, or a :class:`ModelError`."""
    try:
        module.load_state_dict({k: torch.from_numpy(np.array(v)) for k, v in state.items()})
    except RuntimeError as e:
        raise ModelError(f"{path}: weights do not fit the network: {e}") from e
    for name, p in module.state_dict().items():
        if not torch.isfinite(p).all():
            raise ModelError(f"{path}: parameter {name} holds NaN or inf")
    module.eval()
    return module
