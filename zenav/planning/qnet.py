"""The sub-goal Q-network in torch, for training (and the raw-lidar ablation's inference):
the network :mod:`zenav.planning.ddqn` describes, whose deployed forward pass runs in numpy
(``NumpyQNet``). Model files follow :mod:`zenav.policy.modelfile`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
from torch import nn

from zenav.planning.ddqn import LIDAR_CONVS, LOMAP_CONVS, MASKED_Q, HighLevelSpec, check_qnet_meta
from zenav.policy.modelfile import read_model
from zenav.policy.nets import load_weights


def _convs(conv: Any, channels: list[int], layers: tuple[tuple[int, int, int], ...]) -> nn.Module:
    """Convolutions of ``layers`` (kernel, stride, padding) between ``channels``, ReLU after
    each, flattened."""
    mods: list[nn.Module] = []
    for (k, stride, pad), c_in, c_out in zip(layers, channels[:-1], channels[1:], strict=True):
        mods += [conv(c_in, c_out, k, stride=stride, padding=pad), nn.ReLU()]
    return nn.Sequential(*mods, nn.Flatten())


class QNet(nn.Module):
    cx: torch.Tensor  # goal-plane cell centres (buffers, with goal_sigma > 0)
    cy: torch.Tensor

    def __init__(self, spec: HighLevelSpec, hidden: int) -> None:
        super().__init__()
        c1, c2, c3 = spec.channels
        if spec.input == "lidar":  # the ablation: raw scans, 1D convolutions over the beams
            self.conv = _convs(nn.Conv1d, [spec.history, c1, c2, c3], LIDAR_CONVS)
            probe = torch.zeros(1, spec.history, spec.beams)
        else:
            planes = 2 * spec.history + int(spec.goal_plane) + int(spec.trail_plane)
            self.conv = _convs(nn.Conv2d, [planes, c1, c2, c3], LOMAP_CONVS)
            probe = torch.zeros(1, planes, spec.lomap_size, spec.lomap_size)
        self.spec = spec
        if spec.goal_plane or spec.trail_plane:  # cell centres [m], robot frame: axis 0 x, 1 y
            c = (torch.arange(spec.lomap_size) + 0.5 - spec.lomap_size / 2) * spec.lomap_resolution
            self.register_buffer("cx", c[:, None].expand(-1, spec.lomap_size).clone())
            self.register_buffer("cy", c[None, :].expand(spec.lomap_size, -1).clone())
        with torch.no_grad():
            n = self.conv(probe).shape[1]
        self.body = nn.Sequential(nn.Linear(n + 3, hidden), nn.ReLU())
        self.value = nn.Linear(hidden, 1)
        self.advantage = nn.Linear(hidden, spec.sectors)

    # The planes are drawn from squared distances summed per axis: a cell's x depends on its
    # row only and its y on its column only, so each square is taken once per row or column
    # and broadcast, not once per cell (the same floats as squaring at every cell).
    def goal_plane(self, goal: torch.Tensor) -> torch.Tensor:
        """float[B, 1, H, W]: a Gaussian at the goal, pulled in to the map's edge if beyond."""
        sp = self.spec
        half = sp.lomap_size * sp.lomap_resolution / 2
        r = torch.clamp(goal[:, 0] * sp.goal_scale, max=half)[:, None, None]
        gx, gy = r * goal[:, 1, None, None], r * goal[:, 2, None, None]
        d2 = (self.cx[:, :1] - gx) ** 2 + (self.cy[:1, :] - gy) ** 2  # [B, H, 1] + [B, 1, W]
        return torch.exp(-d2 / (2 * sp.goal_sigma**2))[:, None]

    def trail_plane(self, trail: torch.Tensor) -> torch.Tensor:
        """float[B, 1, H, W]: the largest of Gaussians at the trail's points (float[B, k, 2],
        robot frame [m]; padding lies off the map and adds nothing)."""
        px, py = trail[:, :, 0, None, None], trail[:, :, 1, None, None]
        d2 = (self.cx[:, :1] - px) ** 2 + (self.cy[:1, :] - py) ** 2  # [B, k, H, W]
        return torch.exp(-d2.amin(dim=1) / (2 * self.spec.trail_sigma**2))[:, None]

    def inputs(
        self, maps: torch.Tensor, goal: torch.Tensor, trail: torch.Tensor | None = None
    ) -> torch.Tensor:
        """What the convolutions see: the maps, and the goal and trail planes where the spec
        draws them. Two networks of one spec (online and target) can share them."""
        planes = [maps]
        if self.spec.goal_plane:
            planes.append(self.goal_plane(goal))
        if self.spec.trail_plane:
            if trail is None:
                raise ValueError("this network draws a trail: pass the trail points")
            planes.append(self.trail_plane(trail))
        return torch.cat(planes, dim=1) if len(planes) > 1 else maps

    def head(self, x: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        """Q-values [B, sectors] of :meth:`inputs` ``x``."""
        h = self.body(torch.cat([self.conv(x), goal], dim=1))
        a = self.advantage(h)
        return self.value(h) + a - a.mean(dim=1, keepdim=True)

    def forward(
        self, maps: torch.Tensor, goal: torch.Tensor, trail: torch.Tensor | None = None
    ) -> torch.Tensor:
        return self.head(self.inputs(maps, goal, trail), goal)


def masked(q: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Q with disallowed sectors set to :data:`MASKED_Q` (rows with no allowed sector keep all)."""
    none = ~mask.any(dim=1, keepdim=True)
    return torch.where(mask | none, q, torch.full_like(q, MASKED_Q))


def load_qnet(path: Path, spec: HighLevelSpec, hidden: int) -> QNet:
    """The Q-network of a model file (torch), checked against ``spec`` and ``hidden``."""
    state, meta = read_model(path)
    check_qnet_meta(path, meta, spec, hidden)
    return load_weights(path, QNet(spec, hidden), state)
