"""`gargaml train` writes TensorBoard scalars next to metrics.csv (`tensorboard --logdir runs/`)."""
from __future__ import annotations

import pytest

from train_support import TINY, metrics_rows, run_gargaml


def _scalars(run_dir, tag):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    acc = EventAccumulator(str(run_dir))
    acc.Reload()
    return [(e.step, e.value) for e in acc.Scalars(tag)] if tag in acc.Tags()["scalars"] else []


def test_train_writes_tensorboard_events_per_epoch_and_resumes(tmp_path):
    pytest.importorskip("tensorboard")
    res = run_gargaml("train", "--epochs", "2", "--run-dir", "runs/tb", "--in-process", "--no-bag", *TINY,
                      cwd=tmp_path)
    assert res.rc == 0, res.out
    run = tmp_path / "runs" / "tb"
    res = run_gargaml("train", "--resume", "runs/tb", "--epochs", "3", "--in-process", "--no-progress", cwd=tmp_path)
    assert res.rc == 0, res.out
    rows = metrics_rows(run)
    # one step per epoch, at its env steps, none written twice across the resume
    assert [(s, v) for s, v in _scalars(run, "progress/epoch")] == [(int(r["env_steps"]), float(r["epoch"]))
                                                                    for r in rows] and len(rows) == 3
    assert [s for s, _ in _scalars(run, "success/test")] == [int(r["env_steps"]) for r in rows]
    assert [v for _, v in _scalars(run, "success/test")] == pytest.approx([float(r["test_success"]) for r in rows])


def test_no_tensorboard_writes_no_events(tmp_path):
    res = run_gargaml("train", "--epochs", "1", "--run-dir", "runs/q", "--in-process", "--no-bag",
                      "--no-tensorboard", *TINY, cwd=tmp_path)
    assert res.rc == 0, res.out
    assert not list((tmp_path / "runs" / "q").glob("events.out.tfevents.*"))
