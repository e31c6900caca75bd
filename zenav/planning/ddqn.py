"""The learned sub-goal policy: a dueling Q-network over the LOMap stack and the goal.

Input: the LOMaps of this and the previous decisions (uint8, 0 free / 1 occupied / 2 unknown,
newest first) as two binary channels each (occupied, unknown), and the goal as (d / goal_scale
clipped to 1, cos theta, sin theta). With ``goal_sigma`` > 0 (an addition to the paper) the
goal is also drawn into the map as one more plane, a Gaussian of that width at the goal (or
where its direction leaves the map), so the convolutions see it beside the walls between.
With ``trail`` > 0 (an addition too) the robot's positions at this goal's last ``trail``
decisions are drawn as one more plane (Gaussians of ``trail_sigma``, their maximum): memory of
where it has been beyond the four LOMaps, so that it can keep to a detour.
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
from zenav.planning.highlevel import DirectPolicy, HighLevelObs, goal_features, trail_points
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
    trail: int = 0
    trail_sigma: float = 0.0

    @classmethod
    def make(
        cls,
        pcfg: PerceptionConfig,
        history: int,
        goal_scale: float,
        channels: list[int],
        input: str = "lomap",
        goal_sigma: float = 0.0,
        trail: int = 0,
        trail_sigma: float = 0.0,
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
            int(trail),
            float(trail_sigma),
        )

    @property
    def goal_plane(self) -> bool:
        return self.input == "lomap" and self.goal_sigma > 0

    @property
    def trail_plane(self) -> bool:
        return self.input == "lomap" and self.trail > 0 and self.trail_sigma > 0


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
            planes = 2 * spec.history + int(spec.goal_plane) + int(spec.trail_plane)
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
        if spec.goal_plane or spec.trail_plane:  # cell centres [m], robot frame: axis 0 x, 1 y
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

    def trail_plane(self, trail: torch.Tensor) -> torch.Tensor:
        """float[B, 1, H, W]: the largest of Gaussians at the trail's points (float[B, k, 2],
        robot frame [m]; padding lies off the map and adds nothing)."""
        px, py = trail[:, :, 0, None, None], trail[:, :, 1, None, None]
        d2 = (self.cx - px) ** 2 + (self.cy - py) ** 2  # [B, k, H, W]
        return torch.exp(-d2.amin(dim=1) / (2 * self.spec.trail_sigma**2))[:, None]

    def forward(
        self, maps: torch.Tensor, goal: torch.Tensor, trail: torch.Tensor | None = None
    ) -> torch.Tensor:
        if self.spec.goal_plane:
            maps = torch.cat([maps, self.goal_plane(goal)], dim=1)
        if self.spec.trail_plane:
            if trail is None:
                raise ValueError("this network draws a trail: pass the trail points")
            maps = torch.cat([maps, self.trail_plane(trail)], dim=1)
        h = self.body(torch.cat([self.conv(maps), goal], dim=1))
        a = self.advantage(h)
        return self.value(h) + a - a.mean(dim=1, keepdim=True)


class NumpyQNet:
    """:class:`QNet`'s forward pass for one LOMap observation in numpy, for deployment: the
    convolutions as matrix products over sliding windows, channels last, with the weights laid
    out for that once at load. A planner that chooses a sub-goal every twentieth tick runs its
    network with cold caches, where the torch one costs about 2 ms and this a fraction of it
    (``zenav bench policy``); the Q-values agree to float32 rounding (a test holds them).
    One caller at a time: the layers' input buffers are reused from call to call."""

    def __init__(self, net: QNet) -> None:
        if net.spec.input != "lomap":
            raise ValueError("NumpyQNet runs the LOMap network only")
        self.spec = net.spec
        convs = [m for m in net.conv if isinstance(m, nn.Conv2d)]
        # per layer: weights as [(row, column, channel) of the window, out], bias, kernel,
        # stride, and a zero-bordered input buffer (its border is never written)
        self.convs: list[tuple[np.ndarray, np.ndarray, int, int, np.ndarray, int]] = []
        side = self.spec.lomap_size
        for m in convs:
            w = m.weight.detach().numpy().astype(np.float32)  # [out, in, k, k]
            assert m.bias is not None and isinstance(m.padding, tuple)
            k, stride, pad = m.kernel_size[0], m.stride[0], m.padding[0]
            buf = np.zeros((side + 2 * pad, side + 2 * pad, w.shape[1]), np.float32)
            wk = np.ascontiguousarray(w.transpose(2, 3, 1, 0).reshape(-1, len(w)))
            self.convs.append((wk, m.bias.detach().numpy(), k, stride, buf, pad))
            side = (side + 2 * pad - k) // stride + 1
        body = net.body[0]
        assert isinstance(body, nn.Linear)
        wb = body.weight.detach().numpy().astype(np.float32)  # [hidden, C*H*W + 3]
        hidden, n = wb.shape[0], wb.shape[1] - 3
        c3 = convs[-1].out_channels
        side = int(round((n // c3) ** 0.5))
        # torch flattens channels first; the windows here leave channels last
        self.w_maps = np.ascontiguousarray(
            wb[:, :n].reshape(hidden, c3, side, side).transpose(2, 3, 1, 0).reshape(n, hidden)
        )
        self.w_goal = np.ascontiguousarray(wb[:, n:].T)
        self.b_body = body.bias.detach().numpy()
        self.w_value = net.value.weight.detach().numpy()[0]
        self.b_value = float(net.value.bias.detach().numpy()[0])
        self.w_adv = np.ascontiguousarray(net.advantage.weight.detach().numpy().T)
        self.b_adv = net.advantage.bias.detach().numpy()
        if self.spec.goal_plane or self.spec.trail_plane:
            c = (np.arange(self.spec.lomap_size) + 0.5 - self.spec.lomap_size / 2) * float(
                self.spec.lomap_resolution
            )
            self.cx, self.cy = c[:, None].astype(np.float32), c[None, :].astype(np.float32)

    def __call__(
        self, lomaps: np.ndarray, goal: np.ndarray, trail: np.ndarray | None = None
    ) -> np.ndarray:
        """uint8[k, H, W] LOMaps (newest first), float32[3] goal features, float32[n, 2]
        trail points (with a trail plane) -> float32[225] Q."""
        sp = self.spec
        # the input planes go straight into the first layer's buffer: per map occupied and
        # unknown (as encode_lomaps orders them), then the goal plane
        first = self.convs[0][4]
        p0 = self.convs[0][5]
        inner = first[p0 : first.shape[0] - p0, p0 : first.shape[1] - p0]
        m = np.asarray(lomaps).transpose(1, 2, 0)
        k2 = 2 * m.shape[2]
        inner[..., 0:k2:2] = m == 1
        inner[..., 1:k2:2] = m == 2
        if sp.goal_plane:
            half = sp.lomap_size * sp.lomap_resolution / 2
            r = np.float32(min(float(goal[0]) * sp.goal_scale, half))
            d2 = (self.cx - r * goal[1]) ** 2 + (self.cy - r * goal[2]) ** 2
            inner[..., k2] = np.exp(-d2 / np.float32(2 * sp.goal_sigma**2))
        if sp.trail_plane:
            if trail is None:
                raise ValueError("this network draws a trail: pass the trail points")
            t = np.asarray(trail, np.float32)
            d2 = (self.cx[None] - t[:, 0, None, None]) ** 2 + (
                self.cy[None] - t[:, 1, None, None]
            ) ** 2
            inner[..., k2 + int(sp.goal_plane)] = np.exp(
                -d2.min(axis=0) / np.float32(2 * sp.trail_sigma**2)
            )
        x = inner
        for w, b, k, stride, xp, pad in self.convs:
            if xp is not first:
                xp[pad : xp.shape[0] - pad, pad : xp.shape[1] - pad] = x
            win = np.lib.stride_tricks.sliding_window_view(xp, (k, k), axis=(0, 1))
            win = win[: xp.shape[0] - k + 1 : stride, : xp.shape[1] - k + 1 : stride]
            ho, wo = win.shape[:2]
            # each window as (row, column, channel): runs of channels copy contiguously
            x = win.transpose(0, 1, 3, 4, 2).reshape(ho * wo, -1) @ w
            x += b
            np.maximum(x, 0.0, out=x)
            x = x.reshape(ho, wo, -1)
        h = x.reshape(-1) @ self.w_maps + goal @ self.w_goal + self.b_body
        np.maximum(h, 0.0, out=h)
        a = h @ self.w_adv + self.b_adv
        return (h @ self.w_value + self.b_value) + a - a.mean()


def masked(q: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Q with disallowed sectors set to :data:`MASKED_Q` (rows with no allowed sector keep all)."""
    none = ~mask.any(dim=1, keepdim=True)
    return torch.where(mask | none, q, torch.full_like(q, MASKED_Q))


def load_qnet(path: Path, spec: HighLevelSpec, hidden: int) -> QNet:
    state, meta = read_model(path)
    expected = dataclasses.asdict(spec)
    defaults = {f.name: f.default for f in dataclasses.fields(HighLevelSpec)}
    for name in ("goal_sigma", "trail", "trail_sigma"):
        if name not in meta.get("spec", {}) and expected[name] == defaults[name]:
            del expected[name]  # a model from before the field had none of it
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
        # the LOMap network runs in numpy (the lidar ablation's stays in torch)
        self.fast = NumpyQNet(self.net) if spec.input == "lomap" else None
        self.polar = sector_polar(pcfg)
        self.fallback = DirectPolicy(pcfg.range_max)

    def q_values(self, obs: HighLevelObs) -> np.ndarray:
        g = goal_features(*obs.goal_polar, self.spec.goal_scale)
        trail = trail_points(obs.pose, obs.visited, self.spec.trail) if self.spec.trail else None
        if self.fast is not None:
            return self.fast(np.asarray(obs.lomaps), g, trail)
        maps = torch.from_numpy(encode_lomaps(np.asarray(obs.lomaps))[None])
        t = None if trail is None else torch.from_numpy(trail[None])
        with torch.no_grad():
            return self.net(maps, torch.from_numpy(g[None]), t)[0].numpy()

    def choose(self, obs: HighLevelObs) -> tuple[float, float, int]:
        mask = np.asarray(obs.mask, bool)
        if not mask.any():
            return self.fallback.choose(obs)
        q = np.where(mask, self.q_values(obs), MASKED_Q)
        k = int(np.argmax(q))
        d, th = self.polar[k]
        return float(d), float(th), k
