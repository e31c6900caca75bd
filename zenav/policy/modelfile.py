"""Model files, read and run without torch: what the deployed services load.

A model file (``.safetensors``, the safetensors format) holds a trained network's parameters
under their torch state-dict names and, in its header, the metadata as JSON under ``zenav``;
a JSON twin beside it carries the same metadata for people. ``meta["spec"]`` is the
observation layout the weights were trained for and ``meta["net"]`` their sizes: loading
compares both with what the loading config implies and refuses a mismatch, naming the fields,
and refuses a parameter of the wrong shape or holding NaN, naming it.

The deployed networks run in numpy (:class:`NumpyMLP` here, ``NumpyQNet`` in
:mod:`zenav.planning.ddqn`), so a service that runs a learned policy never imports torch
(about 220 MB of memory, and seconds of start-up). Training builds its torch modules from the
same files (:mod:`zenav.policy.nets`). Files of the earlier torch format (``.pt``, a pickled
``{"state_dict", "meta"}``) are still read, with torch; ``zenav models convert`` rewrites one.
"""

from __future__ import annotations

import dataclasses
import json
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from zenav.errors import ModelError
from zenav.policy.features import FeatureSpec, MoverTest

#: the model file's suffix; the header key of its metadata
SUFFIX = ".safetensors"
META_KEY = "zenav"
#: the earlier format's suffix (read with torch)
TORCH_SUFFIX = ".pt"

State = dict[str, np.ndarray]


def write_json_atomic(path: Path, data: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    os.chmod(tmp, 0o644)  # mkstemp makes it private; metadata is for everyone to read
    with os.fdopen(fd, "w") as f:
        json.dump(data, f, indent=2, sort_keys=True)
        f.write("\n")
    os.replace(tmp, path)


def check_model_path(path: Path) -> None:
    """Refuse a model path that is not a ``.safetensors`` file, before any work is done."""
    if Path(path).suffix != SUFFIX:
        raise ValueError(f"{path}: a model file is written as {SUFFIX} (the suffix names it)")


def write_model(path: Path, state: Mapping[str, np.ndarray], meta: dict[str, Any]) -> None:
    """Write ``path`` (.safetensors) and its JSON twin atomically (a crash leaves the old
    files). ``state``: the parameters by name, arrays."""
    from safetensors.numpy import save_file

    path = Path(path)
    check_model_path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    arrays = {k: np.ascontiguousarray(v) for k, v in state.items()}
    save_file(arrays, str(tmp), metadata={META_KEY: json.dumps(meta, sort_keys=True)})
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)
    write_json_atomic(path.with_suffix(".json"), meta)


def read_model(path: Path) -> tuple[State, dict[str, Any]]:
    """(parameters by name, meta) of a model file; any problem reading it is a
    :class:`ModelError` naming the file."""
    path = Path(path)
    if not path.exists():
        raise ModelError(f"{path}: no such model file (train one with `zenav train`)")
    if path.suffix == TORCH_SUFFIX:
        return _read_torch(path)
    from safetensors import SafetensorError, safe_open

    try:
        with safe_open(str(path), framework="np") as f:
            header = f.metadata() or {}
            state = {k: f.get_tensor(k) for k in f.keys()}  # noqa: SIM118 (not a dict)
    except (SafetensorError, OSError, ValueError) as e:
        raise ModelError(f"{path}: not a readable model file ({e})") from e
    if META_KEY not in header:
        raise ModelError(f"{path}: not a zenav model file (no {META_KEY!r} metadata)")
    try:
        meta = json.loads(header[META_KEY])
    except json.JSONDecodeError as e:
        raise ModelError(f"{path}: its metadata is not JSON ({e})") from e
    if not isinstance(meta, dict):
        raise ModelError(f"{path}: its metadata is not a mapping")
    return state, meta


def _read_torch(path: Path) -> tuple[State, dict[str, Any]]:
    import torch

    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # torch raises many kinds here
        raise ModelError(f"{path}: not a readable model file ({e})") from e
    if not isinstance(blob, dict) or "state_dict" not in blob or "meta" not in blob:
        raise ModelError(f"{path}: not a zenav model file (needs state_dict and meta)")
    state = {k: v.detach().cpu().numpy() for k, v in blob["state_dict"].items()}
    return state, blob["meta"]


def convert_model(path: Path, date: str) -> Path:
    """Rewrite a model file of the earlier torch format (``.pt``) as ``.safetensors`` beside it,
    with the same parameters and metadata plus ``converted`` (from which file, its SHA-256,
    by what, ``date``); the JSON twin follows. Returns the new file's path."""
    import hashlib

    path = Path(path)
    if path.suffix != TORCH_SUFFIX:
        raise ModelError(f"{path}: not a {TORCH_SUFFIX} model file (nothing to convert)")
    state, meta = read_model(path)
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    out = path.with_suffix(SUFFIX)
    meta = {
        **meta,
        "converted": {
            "from": path.name,
            "sha256": digest,
            "by": "zenav models convert",
            "date": date,
        },
    }
    write_model(out, state, meta)
    return out


def check_kind(path: Path, meta: dict[str, Any], kind: str) -> None:
    """Refuse a model of the other level (``kind`` in its metadata: "highlevel" or "lowlevel"),
    before its spec's every field reads as a mismatch. A file without a kind is left to the
    spec's check."""
    got = meta.get("kind")
    if got is not None and got != kind:
        raise ModelError(
            f"{path}: a {got} model ({meta.get('algo', '?')}), where a {kind} model is needed"
        )


def check_meta(path: Path, meta: dict[str, Any], key: str, expected: dict[str, Any]) -> None:
    got = meta.get(key)
    if not isinstance(got, dict):
        raise ModelError(f"{path}: metadata has no {key!r}")
    diff = [
        f"{k}: model {got.get(k)!r}, config {v!r}" for k, v in expected.items() if got.get(k) != v
    ]
    if diff:
        raise ModelError(f"{path}: model does not match the config ({key}): " + "; ".join(diff))


def param(path: Path, state: State, name: str, shape: tuple[int, ...]) -> np.ndarray:
    """``state[name]`` as float32, checked to be there, of ``shape`` and finite."""
    if name not in state:
        raise ModelError(f"{path}: weights do not fit the network: no parameter {name}")
    a = state[name]
    if tuple(a.shape) != tuple(shape):
        raise ModelError(
            f"{path}: weights do not fit the network: {name} is {tuple(a.shape)}, "
            f"the network needs {tuple(shape)}"
        )
    if not np.isfinite(a).all():
        raise ModelError(f"{path}: parameter {name} holds NaN or inf")
    return np.asarray(a, np.float32)


class NumpyMLP:
    """The forward pass of a trained fully connected network (``zenav.policy.nets.mlp``: tanh
    between the layers, none after the last) in numpy, for deployment: the same float32
    arithmetic as torch's (to rounding), a handful of calls instead of torch's dispatcher. A
    controller waking at the lidar rate runs each call with cold caches, where the torch actor
    costs about three times the numpy one (``zenav bench policy``)."""

    def __init__(self, layers: list[tuple[np.ndarray, np.ndarray]]) -> None:
        """layers: (weight float[out, in], bias float[out]) of each linear layer, in order."""
        self.layers = [
            (np.ascontiguousarray(w.T, np.float32), np.asarray(b, np.float32), i + 1 < len(layers))
            for i, (w, b) in enumerate(layers)
        ]

    @classmethod
    def from_state(cls, path: Path, state: State, sizes: list[int], prefix: str) -> NumpyMLP:
        """The network of layer ``sizes`` whose parameters are ``prefix``-named in ``state``
        (torch's names: a linear layer at every second place), checked."""
        layers = []
        for i in range(len(sizes) - 1):
            at = f"{prefix}{2 * i}."
            w = param(path, state, at + "weight", (sizes[i + 1], sizes[i]))
            layers.append((w, param(path, state, at + "bias", (sizes[i + 1],))))
        return cls(layers)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """float32[N, in] -> float32[N, out]."""
        h = np.asarray(x, np.float32)
        for w, b, tanh in self.layers:
            h = h @ w
            h += b
            if tanh:
                np.tanh(h, out=h)
        return h


def model_spec(path: Path, meta: dict[str, Any], spec: FeatureSpec) -> FeatureSpec:
    """``spec`` (what the config fixes) with the mover flags and their test that the model was
    trained with, by its metadata."""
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


def check_actor_meta(
    path: Path, meta: dict[str, Any], spec: FeatureSpec, hidden: list[int], algo: str
) -> None:
    """Refuse an actor trained for another level, observation layout, network or algorithm."""
    check_kind(path, meta, "lowlevel")
    got = dict(meta.get("spec") or {})
    if got and "movers" not in got:  # a model from before the mover flags has none
        got.update(movers=False, **MoverTest().fields())
    check_meta(path, {**meta, "spec": got}, "spec", dataclasses.asdict(spec))
    check_meta(path, meta, "net", {"hidden": list(hidden)})
    if algo and meta.get("algo") != algo:
        raise ModelError(f"{path}: trained with {meta.get('algo')!r}, config asks for {algo!r}")


def read_actor_mean(
    path: Path, spec: FeatureSpec, hidden: list[int], algo: str = ""
) -> tuple[NumpyMLP, FeatureSpec]:
    """The deployed actor's mean (the Gaussian's, in numpy) and the layout it reads: ``spec``
    with the model's mover flags (:func:`model_spec`); checked as training's loader checks."""
    state, meta = read_model(path)
    spec = model_spec(path, meta, spec)
    check_actor_meta(path, meta, spec, hidden, algo)
    param(path, state, "log_std", (2,))
    return NumpyMLP.from_state(path, state, [spec.obs_dim, *hidden, 2], "net."), spec
