"""metrics.csv -> TensorBoard scalars, written next to it (so `tensorboard --logdir runs/` works).

    tb = MetricsToTensorBoard("runs/x")   # event files in runs/x/, one step per epoch
    tb.update()                          # writes the rows not yet written; again as the run goes on
    tb.close()

Each epoch's row is written at global_step = its `env_steps` (the training env steps
collected so far), so that runs whose epochs differ in env steps (GARGAML's hold its
post-adaptation episodes too) line up in TensorBoard; `progress/epoch` gives the epoch.

Tags: `success/train`, `success/test`, `success/test_<task>`, `success/post_adapt`,
`loss/critic`, `loss/actor`, `loss/meta`, `sac/alpha`, `sac/entropy`, `sac/td_target`,
`meta/grad_norm`, `progress/epoch`, `progress/env_steps`, `progress/episodes`,
`progress/grad_updates`, `progress/wall_time_s`. A resumed run that rewrote metrics.csv
to fewer rows (its checkpoint's epoch) is continued with TensorBoard's purge_step, which
hides the events after the last epoch kept. The epochs written so far are kept in
`.tensorboard_epochs` beside the events.
"""
from __future__ import annotations

import math
from pathlib import Path

from .metrics_csv import read_metrics

MARKER = ".tensorboard_epochs"
TAGS = {"train_success": "success/train", "test_success": "success/test",
        "post_adapt_success": "success/post_adapt", "critic_loss": "loss/critic", "actor_loss": "loss/actor",
        "meta_loss": "loss/meta", "alpha": "sac/alpha", "entropy": "sac/entropy", "td_target": "sac/td_target",
        "meta_grad_norm": "meta/grad_norm", "epoch": "progress/epoch", "env_steps": "progress/env_steps",
        "episodes": "progress/episodes", "grad_updates": "progress/grad_updates", "wall_time_s": "progress/wall_time_s"}


def tag_of(column: str) -> str | None:
    if column in TAGS:
        return TAGS[column]
    if column.startswith("test_success_"):
        return f"success/test_{column.removeprefix('test_success_')}"
    return None


class MetricsToTensorBoard:
    def __init__(self, run_dir: str | Path) -> None:
        self.run_dir = Path(run_dir)
        self.writer = None
        try:
            self.written = int((self.run_dir / MARKER).read_text().strip() or 0)
        except (OSError, ValueError):
            self.written = 0

    def update(self) -> int:
        """Write the rows after the last written epoch; returns how many were written."""
        rows = read_metrics(self.run_dir / "metrics.csv")
        epochs, steps = [], []
        for row in rows:
            try:
                epochs.append(int(row["epoch"]))
                steps.append(int(row["env_steps"]))
            except (KeyError, TypeError, ValueError):
                return 0
        if len(rows) < self.written:          # resumed: metrics.csv rewound to the checkpoint's epoch
            self.close()
            self.written = len(rows)
        new = [(e, s, r) for e, s, r in zip(epochs, steps, rows) if e > self.written]
        if not new:
            return 0
        if self.writer is None:
            from torch.utils.tensorboard import SummaryWriter
            # purge_step: the events after the last epoch kept, from an earlier (killed) writer, are hidden
            kept = steps[epochs.index(self.written)] if self.written in epochs else -1
            self.writer = SummaryWriter(str(self.run_dir), purge_step=kept + 1)
        for _, step, row in new:
            for column, text in row.items():
                tag = tag_of(column)
                if tag is None or text in (None, ""):
                    continue
                try:
                    value = float(text)
                except ValueError:
                    continue
                if math.isfinite(value):
                    self.writer.add_scalar(tag, value, global_step=step)
        self.writer.flush()
        self.written = new[-1][0]
        (self.run_dir / MARKER).write_text(f"{self.written}\n")
        return len(new)

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
            self.writer = None


def write_run(run_dir: str | Path, rewrite: bool = False) -> int:
    """Events for a run directory's metrics.csv (`rewrite`: from epoch 1 again); rows written."""
    tb = MetricsToTensorBoard(run_dir)
    if rewrite:
        tb.written = 0
    try:
        return tb.update()
    finally:
        tb.close()
