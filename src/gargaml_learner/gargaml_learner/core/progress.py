"""What a training run shows while it runs: a tqdm bar over episodes and one line per epoch.

The one reporter of the code base: ``Trainer.train`` drives it (``Trainer(progress=...)``), for
`gargaml train` over ROS and for in-process runs alike.
"""
from __future__ import annotations

import math
import sys
import time


def format_pct(value) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a (no evaluation)"
    return f"{100 * float(value):.1f}%"


def epoch_line(row: dict, epochs: int, elapsed_s: float) -> str:
    """One epoch's metrics row as the line the console shows (per-task test success included)."""
    per_task = "".join(f"{k.removeprefix('test_success_Fetch')} {format_pct(v)} " for k, v in row.items()
                       if k.startswith("test_success_"))
    return (f"epoch {row['epoch']:>3}/{epochs} task {row.get('task', '')} "
            f"train {format_pct(row.get('train_success'))} test {format_pct(row.get('test_success'))} "
            f"{per_task}env_steps {row['env_steps']} updates {row['grad_updates']} "
            f"critic_loss {row.get('critic_loss', float('nan')):.4f} alpha {row.get('alpha', float('nan')):.4f} "
            f"({elapsed_s:.1f} s)")


def _is_terminal(stream) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):  # no isatty, or closed
        return False


class ProgressReporter:
    """A tqdm bar over episodes (live success and env steps/s) and one line per epoch.

    Args:
        cfg: the run's config (algorithm, tasks, episodes and epochs: the bar's length).
        enabled: show the bar (only where ``stream`` is a terminal); the epoch lines are
            printed either way, to the bar or, without one, to stdout.
        stream: where the bar goes (default stderr).
    """

    def __init__(self, cfg, enabled: bool, stream=None) -> None:
        self.stream = sys.stderr if stream is None else stream
        # a bar in a log file is carriage returns and fragments glued to the epoch lines
        self.cfg, self.enabled = cfg, enabled and _is_terminal(self.stream)
        self.bar = None
        self._t0 = self._epoch_t0 = time.perf_counter()
        self._steps0 = 0
        self._recent: list[float] = []
        self.trainer = None

    def start(self, trainer, end_epoch: int | None = None) -> None:
        """Training (``trainer``: epoch and env_steps so far) goes on until ``end_epoch``
        (default ``cfg.epochs``): the bar starts where the run stands."""
        self._steps0, self._t0 = trainer.env_steps, time.perf_counter()
        self._epoch_t0 = time.perf_counter()
        self.trainer = trainer
        if self.enabled:
            from tqdm import tqdm
            tasks_per_cycle = max(1, len(self.cfg.tasks)) if self.cfg.algorithm == "gargaml" else 1
            per_epoch = self.cfg.episodes_per_cycle * self.cfg.cycles * tasks_per_cycle
            end = self.cfg.epochs if end_epoch is None else end_epoch
            self.bar = tqdm(total=per_epoch * end, initial=per_epoch * trainer.epoch,
                            desc=self.cfg.algorithm, unit="ep", dynamic_ncols=True, file=self.stream)

    def on_episode_end(self, episodes) -> None:
        if episodes.phase == "eval":
            return
        self._recent = (self._recent + [float(s) for s in episodes.success])[-50:]
        if self.bar is not None:
            self.bar.update(len(episodes.success))
            elapsed = time.perf_counter() - self._t0
            rate = (self.trainer.env_steps - self._steps0) / elapsed if elapsed > 0 else 0.0
            self.bar.set_postfix(task=episodes.task.removeprefix("Fetch"),
                                 success=f"{sum(self._recent) / len(self._recent):.2f}", steps_s=f"{rate:.0f}")

    def on_epoch_end(self, row: dict) -> None:
        now = time.perf_counter()
        line = epoch_line(row, self.cfg.epochs, now - self._epoch_t0)
        self._epoch_t0 = now
        if self.bar is not None:
            self.bar.write(line)
        else:
            print(line, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None
