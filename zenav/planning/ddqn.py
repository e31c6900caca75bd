"""The learned sub-goal policy: a dueling Q-network over the LOMap stack and the goal.

Input: the LOMaps of this and the previous decisions (uint8, 0 free / 1 occupied / 2 unknown,
newest first) as two binary channels each (occupied, unknown), and the goal as (d / goal_scale
clipped to 1, cos theta, sin theta). With ``goal_sigma`` > 0 (an addition to the paper) the
goal is also drawn into the map as one more plane, a Gaussian of that width at the goal (or
where its direction leaves the map), so the convolutions see it beside the walls between.
Encoder: three strided convolutions; the goal joins after them; a hidden layer; dueling heads
V(s) and A(s, a) over the 225 sectors, combined as Q = V + A - mean(A). Acting is greedy over the allowed sectors only.

Model files follow :mod:`zenav.policy.nets` (``.pt`` with metadata, JSON twin); loading
checks the observation layout (``meta["spec"]``) against the config.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from zenav.perception.core import PerceptionConfig, sector_polar
from zenav.planning.highlevel import DirectPolicy, HighLevelObs, goal_features
from zenav.policy.nets import check_meta, load_weights, read_model

#: Q-value given to masked sectors (large and finite: -inf turns into NaN in the dueling mean).
MASKED_Q = -1e9


@dataclass(frozen=True)
class HighLevelSpec:
    """What fixes the network's input and output: stored in each model's metadata."""

    history: int
    lomap_size: int
    lomap_resolution: float
    sectors: int
    range_min: float
    range_max: float
    goal_scale: float
    channels: list[int]
    input: str = "lomap"
    beams: int = 1080
    goal_sigma: float = 0.0

    @classmethod
    def make(
        cls,
        pcfg: PerceptionConfig,
        history: int,
        goal_scale: float,
        channels: list[int],
        input: str = "lomap",
        goal_sigma: float = 0.0,
    ) -> HighLevelSpec:
        return cls(
            int(history),
            pcfg.lomap_size,
            float(pcfg.lomap_resolution),
            pcfg.sectors,
            float(pcfg.range_min),
            float(pcfg.range_max),
            float(goal_scale),
            list(channels),
            input,
            pcfg.beams,
            float(goal_sigma),
        )

    @property
    def goal_plane(self) -> bool:
        return self.input == "lomap" and self.goal_sigma > 0


def encode_lomaps(stacks: np.ndarray) -> np.ndarray:
    """uint8[..., k, H, W] LOMap stacks -> float32[..., 2k, H, W] (occupied, unknown) planes."""
    occ = (stacks == 1).astype(np.float32)
    unk = (stacks == 2).astype(np.float32)
    out = np.stack([occ, unk], axis=-3)  # [..., k, 2, H, W]
    return out.reshape(*stacks.shape[:-3], 2 * stacks.shape[-3], *stacks.shape[-2:])


class QNet(nn.Module):
    cx: torch.Tensor  # goal-plane cell centres (buffers, with goal_sigma > 0)
    cy: torch.Tensor

    def __init__(self, spec: HighLevelSpec, hidden: int) -> None:
        super().__init__()
        c1, c2, c3 = spec.channels
        if spec.input == "lidar":  # the ablation: raw scans, 1D convolutions over the beams
            self.conv = nn.Sequential(
                nn.Conv1d(spec.history, c1, 7, stride=3, padding=3),
                nn.ReLU(),
                nn.Conv1d(c1, c2, 5, stride=3, padding=2),
                nn.ReLU(),
                nn.Conv1d(c2, c3, 3, stride=3, padding=1),
                nn.ReLU(),
                nn.Flatten(),
            )
            probe = torch.zeros(1, spec.history, spec.beams)
        else:
            planes = 2 * spec.history + int(spec.goal_plane)
            self.conv = nn.Sequential(
                nn.Conv2d(planes, c1, 5, stride=2, padding=2),
                nn.ReLU(),
                nn.Conv2d(c1, c2, 3, stride=2, padding=1),
                nn.ReLU(),
                nn.Conv2d(c2, c3, 3, stride=2, padding=1),
                nn.ReLU(),
                nn.Flatten(),
            )
            probe = torch.zeros(1, planes, spec.lomap_size, spec.lomap_size)
        self.spec = spec
        if spec.goal_plane:  # cell centres [m], robot frame: axis 0 along x, axis 1 along y
            c = (torch.arange(spec.lomap_size) + 0.5 - spec.lomap_size / 2) * spec.lomap_resolution
            self.register_buffer("cx", c[:, None].expand(-1, spec.lomap_size).clone())
            self.register_buffer("cy", c[None, :].expand(spec.lomap_size, -1).clone())
        with torch.no_grad():
            n = self.conv(probe).shape[1]
        self.body = nn.Sequential(nn.Linear(n + 3, hidden), nn.ReLU())
        self.value = nn.Linear(hidden, 1)
        self.advantage = nn.Linear(hidden, spec.sectors)

    def goal_plane(self, goal: torch.Tensor) -> torch.Tensor:
        """float[B, 1, H, W]: a Gaussian at the goal, pulled in to the map's edge if beyond."""
        sp = self.spec
        half = sp.lomap_size * sp.lomap_resolution / 2
        r = torch.clamp(goal[:, 0] * sp.goal_scale, max=half)[:, None, None]
        gx, gy = r * goal[:, 1, None, None], r * goal[:, 2, None, None]
        d2 = (self.cx - gx) ** 2 + (self.cy - gy) ** 2
        return torch.exp(-d2 / (2 * sp.goal_sigma**2))[:, None]

    def forward(self, maps: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        if self.spec.goal_plane:
            maps = torch.cat([maps, self.goal_plane(goal)], dim=1)
        h = self.body(torch.cat([self.conv(maps), goal], dim=1))
        a = self.advantage(h)
        return self.value(h) + a - a.mean(dim=1, keepdim=True)


def masked(q: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Q with disallowed sectors set to :data:`MASKED_Q` (rows with no allowed sector keep all)."""
    none = ~mask.any(dim=1, keepdim=True)
    return torch.where(mask | none, q, torch.full_like(q, MASKED_Q))


def load_qnet(path: Path, spec: HighLevelSpec, hidden: int) -> QNet:
    state, meta = read_model(path)
    expected = dataclasses.asdict(spec)
    if "goal_sigma" not in meta.get("spec", {}) and spec.goal_sigma == 0:
        del expected["goal_sigma"]  # a model from before the field had no goal plane
    check_meta(path, meta, "spec", expected)
    check_meta(path, meta, "net", {"hidden": hidden})
    return load_weights(path, QNet(spec, hidden), state)


class DDQNPolicy:
    """The trained sub-goal policy for :class:`~zenav.planning.highlevel.HighLevel`: the
    allowed sector of highest Q. With no sector allowed it falls back to the direct policy."""

    def __init__(
        self, path: Path, pcfg: PerceptionConfig, spec: HighLevelSpec, hidden: int, threads: int
    ) -> None:
        torch.set_num_threads(threads)
        self.spec = spec
        self.net = load_qnet(path, spec, hidden)
        self.polar = sector_polar(pcfg)
        self.fallback = DirectPolicy(pcfg.range_max)

    def q_values(self, obs: HighLevelObs) -> np.ndarray:
        maps = torch.from_numpy(encode_lomaps(np.asarray(obs.lomaps))[None])
        g = torch.from_numpy(goal_features(*obs.goal_polar, self.spec.goal_scale)[None])
        with torch.no_grad():
            return self.net(maps, g)[0].numpy()

    def choose(self, obs: HighLevelObs) -> tuple[float, float, int]:
        mask = np.asarray(obs.mask, bool)
        if not mask.any():
            return self.fallback.choose(obs)
        q = np.where(mask, self.q_values(obs), MASKED_Q)
        k = int(np.argmax(q))
        d, th = self.polar[k]
        return float(d), float(th), k
