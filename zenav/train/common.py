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
RESUMABLE = ("total_steps", "run_dir", "model", "checkpoint_every", "threads", "tensorboard")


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


class TrainLog:
    """A run's training log: one row per call of :meth:`write`, appended to ``run_dir/log.csv``
    and, with ``tensorboard``, its numbers as scalars (at the row's ``steps``) to TensorBoard
    event files in ``run_dir/tb`` (``tensorboard --logdir runs``).

    A fresh run starts both afresh. A run resumed at ``resume_steps`` keeps only the rows up
    to its checkpoint in the CSV, and TensorBoard drops later events (``purge_step``): the
    steps between the last checkpoint and an interruption are run again, and logged once."""

    def __init__(
        self,
        run_dir: Path,
        fields: list[str],
        resume_steps: int | None = None,
        tensorboard: bool = True,
    ) -> None:
        self.path = run_dir / "log.csv"
        self.fields = fields
        run_dir.mkdir(parents=True, exist_ok=True)
        kept: list[dict[str, str]] = []
        if resume_steps is not None and self.path.exists():
            with self.path.open(newline="") as f:
                kept = [r for r in csv.DictReader(f) if float(r["steps"]) <= resume_steps]
        tmp = self.path.with_suffix(".csv.tmp")
        with tmp.open("w", newline="") as f:
            w = csv.DictWriter(f, fields, extrasaction="ignore")
            w.writeheader()
            w.writerows(kept)
        tmp.replace(self.path)
        self.tb: Any = None
        if tensorboard:
            from torch.utils.tensorboard import SummaryWriter

            self.tb = SummaryWriter(
                str(run_dir / "tb"),
                purge_step=None if resume_steps is None else resume_steps + 1,
            )

    def write(self, row: dict[str, Any]) -> None:
        with self.path.open("a", newline="") as f:
            csv.DictWriter(f, self.fields, extrasaction="ignore").writerow(row)
        if self.tb is not None:
            step = int(row["steps"])
            for k in self.fields:
                v = row.get(k)
                if k != "steps" and isinstance(v, (int, float)) and not isinstance(v, bool):
                    self.tb.add_scalar(k, float(v), step)
            self.tb.flush()

    def close(self) -> None:
        if self.tb is not None:
            self.tb.close()


#: What a fine-tuned model's metadata keeps of the model it started from.
INIT_FIELDS = ("algo", "config_hash", "steps", "wall_time_s", "date", "commit", "eval")


def init_record(model: str, meta: dict[str, Any]) -> dict[str, Any]:
    """The ``init`` entry of a fine-tuned model's metadata: the starting model and its story."""
    return {"model": model, **{k: meta.get(k) for k in INIT_FIELDS}}


def add_init(meta: dict[str, Any], init: dict[str, Any], steps: int, wall_s: float) -> None:
    """Record in an exported model's ``meta`` what it was fine-tuned from (if anything), with
    the steps and wall time from scratch: its own plus those of the model it started from."""
    if not init:
        return
    meta["init"] = init
    meta["steps_from_scratch"] = steps + int(init.get("steps") or 0)
    meta["wall_time_from_scratch_s"] = round(wall_s + float(init.get("wall_time_s") or 0.0), 1)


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
