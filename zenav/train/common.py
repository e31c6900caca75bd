"""What the trainers share: resumable checkpoints checked against their config, the metadata
stamp of an exported model, and the training log's columns for plotting."""

from __future__ import annotations

import csv
import datetime
import platform
from pathlib import Path
from typing import Any

import numpy as np
import torch

from zenav.config import config_hash, git_commit, to_dict
from zenav.errors import ConfigError

#: Training-config fields that may change between a run and its resumption (the budget, where
#: things go, threads); everything else must match the checkpoint's.
RESUMABLE = ("total_steps", "run_dir", "model", "checkpoint_every", "threads")


def resume_hash(train_cfg: Any, env_cfg: Any) -> str:
    train = {k: v for k, v in to_dict(train_cfg).items() if k not in RESUMABLE}
    return config_hash({"train": train, "env": to_dict(env_cfg)})


def save_checkpoint(state: dict[str, Any], run_dir: Path) -> None:
    """Write ``run_dir/checkpoint.pt`` atomically (a crash leaves the previous one)."""
    run_dir.mkdir(parents=True, exist_ok=True)
    tmp = run_dir / "checkpoint.pt.tmp"
    torch.save(state, tmp)
    tmp.replace(run_dir / "checkpoint.pt")


def load_checkpoint(run_dir: Path, expected_hash: str) -> dict[str, Any]:
    path = run_dir / "checkpoint.pt"
    if not path.exists():
        raise ConfigError(str(path), "", "no checkpoint to resume from")
    st: dict[str, Any] = torch.load(path, map_location="cpu", weights_only=False)
    if st.get("config_hash") != expected_hash:
        raise ConfigError(
            str(path), "", "checkpoint was made with another config; resume needs the same"
        )
    return st


def start_log(run_dir: Path, fields: list[str], resume: bool) -> Path:
    """The run's ``log.csv``: a fresh one with its header, or the existing one to append to."""
    log = run_dir / "log.csv"
    if not resume:
        run_dir.mkdir(parents=True, exist_ok=True)
        with log.open("w", newline="") as f:
            csv.DictWriter(f, fields).writeheader()
    return log


def stamp() -> dict[str, Any]:
    """Date, commit and machine of an exported model's metadata."""
    return {
        "date": datetime.date.today().isoformat(),
        "commit": git_commit(),
        "machine": f"{platform.machine()}, {platform.processor() or 'cpu'}, "
        f"{torch.get_num_threads()} torch threads",
    }


def log_columns(csv_path: Path) -> dict[str, np.ndarray] | None:
    """The training log as float columns (blank cells NaN); None for an empty log."""
    with csv_path.open() as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return None
    return {
        k: np.array([float(r[k]) if r.get(k) not in ("", None) else np.nan for r in rows])
        for k in rows[0]
    }
