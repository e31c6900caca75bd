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

Model files follow :mod:`zenav.policy.modelfile` (weights and metadata, JSON twin); loading
checks the observation layout (``meta["spec"]``) against the config. Deployed, the LOMap
network runs in numpy (:class:`NumpyQNet`) and this module never imports torch; the torch
network (training, the raw-lidar ablation) is :mod:`zenav.planning.qnet`'s.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from zenav.perception.core import PerceptionConfig, sector_polar
from zenav.planning.highlevel import DirectPolicy, HighLevelObs, goal_features, trail_points
from zenav.policy.modelfile import State, check_kind, check_meta, param, read_model

#: Q-value given to masked sectors (large and finite: -inf turns into NaN in the dueling mean).
MASKED_Q = -1e9
#: the encoder's three convolutions, (kernel, stride, padding) each: over the LOMap planes
#: (2D), and over the beams in the raw-lidar ablation (1D)
LOMAP_CONVS = ((5, 2, 2), (3, 2, 1), (3, 2, 1))
LIDAR_CONVS = ((7, 3, 3), (5, 3, 2), (3, 3, 1))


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


class NumpyQNet:
    """The Q-network's forward pass for one LOMap observation in numpy, for deployment: the
    convolutions as matrix products over sliding windows, channels last, with the weights laid
    out for that once at load. A planner that chooses a sub-goal every twentieth tick runs its
    network with cold caches, where the torch one costs about 2 ms and this a fraction of it
    (``zenav bench policy``); the Q-values agree to float32 rounding (a test holds them).
    One caller at a time: the layers' input buffers are reused from call to call."""

    def __init__(self, spec: HighLevelSpec, hidden: int, state: State, path: Path) -> None:
        """The network ``spec`` and ``hidden`` describe, with the parameters ``state`` (torch's
        names), each checked for its shape and finite values (``path`` names the file)."""
        if spec.input != "lomap":
            raise ValueError("NumpyQNet runs the LOMap network only")
        self.spec = spec
        # per layer: weights as [(row, column, channel) of the window, out], bias, kernel,
        # stride, and a zero-bordered input buffer (its border is never written)
        self.convs: list[tuple[np.ndarray, np.ndarray, int, int, np.ndarray, int]] = []
        side = spec.lomap_size
        c_in = 2 * spec.history + int(spec.goal_plane) + int(spec.trail_plane)
        for i, ((k, stride, pad), c_out) in enumerate(zip(LOMAP_CONVS, spec.channels, strict=True)):
            w = param(path, state, f"conv.{2 * i}.weight", (c_out, c_in, k, k))  # [out, in, k, k]
            b = param(path, state, f"conv.{2 * i}.bias", (c_out,))
            buf = np.zeros((side + 2 * pad, side + 2 * pad, c_in), np.float32)
            wk = np.ascontiguousarray(w.transpose(2, 3, 1, 0).reshape(-1, c_out))
            self.convs.append((wk, b, k, stride, buf, pad))
            side = (side + 2 * pad - k) // stride + 1
            c_in = c_out
        n = c_in * side * side
        wb = param(path, state, "body.0.weight", (hidden, n + 3))
        # torch flattens channels first; the windows here leave channels last
        self.w_maps = np.ascontiguousarray(
            wb[:, :n].reshape(hidden, c_in, side, side).transpose(2, 3, 1, 0).reshape(n, hidden)
        )
        self.w_goal = np.ascontiguousarray(wb[:, n:].T)
        self.b_body = param(path, state, "body.0.bias", (hidden,))
        self.w_value = param(path, state, "value.weight", (1, hidden))[0]
        self.b_value = float(param(path, state, "value.bias", (1,))[0])
        self.w_adv = np.ascontiguousarray(
            param(path, state, "advantage.weight", (spec.sectors, hidden)).T
        )
        self.b_adv = param(path, state, "advantage.bias", (spec.sectors,))
        if spec.goal_plane or spec.trail_plane:
            c = (np.arange(spec.lomap_size) + 0.5 - spec.lomap_size / 2) * float(
                spec.lomap_resolution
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


def check_qnet_meta(path: Path, meta: dict[str, Any], spec: HighLevelSpec, hidden: int) -> None:
    """Refuse a sub-goal model of the other level, or trained for another input layout or
    network size."""
    check_kind(path, meta, "highlevel")
    expected = dataclasses.asdict(spec)
    defaults = {f.name: f.default for f in dataclasses.fields(HighLevelSpec)}
    for name in ("goal_sigma", "trail", "trail_sigma"):
        if name not in meta.get("spec", {}) and expected[name] == defaults[name]:
            del expected[name]  # a model from before the field had none of it
    check_meta(path, meta, "spec", expected)
    check_meta(path, meta, "net", {"hidden": hidden})


class DDQNPolicy:
    """The trained sub-goal policy for :class:`~zenav.planning.highlevel.HighLevel`: the
    allowed sector of highest Q, or ``tie_break(obs, masked_q)``'s choice (e.g.
    :class:`~zenav.planning.local.LocalTieBreak`); on a decision whose line was lost
    (``obs.reason`` "lost"), ``lost_tie_break``'s where one is given. With no sector allowed it
    falls back to the direct policy. The LOMap network runs in numpy; the raw-lidar ablation's in torch
    (``threads``)."""

    def __init__(
        self,
        path: Path,
        pcfg: PerceptionConfig,
        spec: HighLevelSpec,
        hidden: int,
        threads: int,
        tie_break: Callable[[HighLevelObs, np.ndarray], int] | None = None,
        lost_tie_break: Callable[[HighLevelObs, np.ndarray], int] | None = None,
    ) -> None:
        self.spec = spec
        self.tie_break = tie_break
        self.lost_tie_break = lost_tie_break
        self.path = path
        state, meta = read_model(path)
        check_qnet_meta(path, meta, spec, hidden)
        self.fast: NumpyQNet | None = None
        self.net: Any = None  # the torch network, for the lidar ablation only
        if spec.input == "lomap":
            self.fast = NumpyQNet(spec, hidden, state, path)
        else:
            import torch

            from zenav.planning.qnet import QNet
            from zenav.policy.nets import load_weights

            torch.set_num_threads(threads)
            self.net = load_weights(path, QNet(spec, hidden), state)
        self.polar = sector_polar(pcfg)
        self.fallback = DirectPolicy(pcfg.range_max)

    def q_values(self, obs: HighLevelObs) -> np.ndarray:
        g = goal_features(*obs.goal_polar, self.spec.goal_scale)
        trail = trail_points(obs.pose, obs.visited, self.spec.trail) if self.spec.trail else None
        if self.fast is not None:
            return self.fast(np.asarray(obs.lomaps), g, trail)
        import torch

        maps = torch.from_numpy(encode_lomaps(np.asarray(obs.lomaps))[None])
        t = None if trail is None else torch.from_numpy(trail[None])
        with torch.no_grad():
            return self.net(maps, torch.from_numpy(g[None]), t)[0].numpy()

    def choose(self, obs: HighLevelObs) -> tuple[float, float, int]:
        mask = np.asarray(obs.mask, bool)
        if not mask.any():
            return self.fallback.choose(obs)
        q = np.where(mask, self.q_values(obs), MASKED_Q)
        tie_break = self.tie_break
        if obs.reason == "lost" and self.lost_tie_break is not None:
            tie_break = self.lost_tie_break
        k = int(np.argmax(q)) if tie_break is None else tie_break(obs, q)
        d, th = self.polar[k]
        return float(d), float(th), k
