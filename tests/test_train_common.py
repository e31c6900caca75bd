"""The trainers' shared log: CSV rows and TensorBoard scalars, kept consistent over a resume."""

from __future__ import annotations

import csv
import time
import types
from pathlib import Path

import pytest
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
from tensorboard.summary.writer import event_file_writer

from zenav.train.common import TrainLog

FIELDS = ["steps", "loss", "eval_SR"]


def scalars(run_dir: Path, tag: str) -> list[tuple[int, float]]:
    acc = EventAccumulator(str(run_dir / "tb"))
    acc.Reload()
    return [(e.step, e.value) for e in acc.Scalars(tag)]


def rows(run_dir: Path) -> list[dict[str, str]]:
    with (run_dir / "log.csv").open(newline="") as f:
        return list(csv.DictReader(f))


def test_rows_go_to_the_csv_and_to_tensorboard(tmp_path: Path):
    log = TrainLog(tmp_path, FIELDS)
    log.write({"steps": 10, "loss": 0.5, "eval_SR": ""})  # blank cells are not scalars
    log.write({"steps": 20, "loss": 0.25, "eval_SR": 80.0, "extra": 1.0})
    log.close()
    assert [r["steps"] for r in rows(tmp_path)] == ["10", "20"]
    assert scalars(tmp_path, "loss") == [(10, 0.5), (20, 0.25)]
    assert scalars(tmp_path, "eval_SR") == [(20, 80.0)]


def test_a_resume_logs_the_steps_after_its_checkpoint_once(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
):
    """Rows logged after the checkpoint (at 20) and before an interruption are dropped: the
    resumed run logs those steps again."""
    log = TrainLog(tmp_path, FIELDS)
    for s in (10, 20, 30):
        log.write({"steps": s, "loss": float(s)})
    log.close()
    # event files are read in the order of their names, which begin with the second they were
    # made in: the resumed run's must come later, as it would from a later process
    later = types.SimpleNamespace(time=lambda: time.time() + 10.0)
    monkeypatch.setattr(event_file_writer, "time", later)
    log = TrainLog(tmp_path, FIELDS, resume_steps=20)
    log.write({"steps": 30, "loss": -1.0})
    log.close()
    assert [(r["steps"], r["loss"]) for r in rows(tmp_path)] == [
        ("10", "10.0"),
        ("20", "20.0"),
        ("30", "-1.0"),
    ]
    assert scalars(tmp_path, "loss") == [(10, 10.0), (20, 20.0), (30, -1.0)]


def test_without_tensorboard_only_the_csv_is_written(tmp_path: Path):
    log = TrainLog(tmp_path, FIELDS, tensorboard=False)
    log.write({"steps": 1, "loss": 2.0})
    log.close()
    assert rows(tmp_path)[0]["loss"] == "2.0" and not (tmp_path / "tb").exists()
