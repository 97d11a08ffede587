"""What `gargaml train` prints: a live bar on a terminal, plain epoch lines in a log file."""
from __future__ import annotations

import fcntl
import io
import os
import struct
import termios
from types import SimpleNamespace

from gargaml_learner.core.config import load_config
from gargaml_learner.core.progress import ProgressReporter

ROW = {"epoch": 1, "task": "FetchReach", "train_success": 0.5, "test_success": 1.0, "env_steps": 100,
       "grad_updates": 10, "critic_loss": 0.1, "alpha": 0.2}


def _report(stream, capsys):
    cfg = load_config("fast", ["epochs=2"])
    reporter = ProgressReporter(cfg, enabled=True, stream=stream)
    reporter.start(SimpleNamespace(env_steps=0, epoch=0))
    reporter.on_episode_end(SimpleNamespace(phase="train", success=[1.0, 0.0], task="FetchReach"))
    reporter.on_epoch_end(ROW)
    had_bar = reporter.bar is not None
    reporter.close()
    return had_bar, capsys.readouterr().out


def test_no_bar_when_the_output_is_not_a_terminal(capsys):
    log = io.StringIO()  # like `gargaml train > log 2>&1`
    had_bar, out = _report(log, capsys)
    assert not had_bar and log.getvalue() == ""
    assert out.startswith("epoch   1/2 task FetchReach train 50.0% test 100.0%") and "\r" not in out


def test_a_bar_on_a_terminal(capsys):
    leader, follower = os.openpty()
    fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))  # 100 columns
    try:
        with os.fdopen(follower, "w", closefd=False) as tty:
            had_bar, out = _report(tty, capsys)
            tty.flush()
        shown = os.read(leader, 65536).decode()
    finally:
        os.close(leader)
        os.close(follower)
    assert had_bar
    assert "\r" in shown and "2/" in shown and "success=0.50" in shown  # the live bar
    assert out.startswith("epoch   1/2 task FetchReach")
