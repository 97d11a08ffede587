"""The `gargaml` command line as a whole: output into pipes that close early."""
from __future__ import annotations

import subprocess
import sys

import pytest


@pytest.fixture
def small_bag(tmp_path):
    from train_support import write_string_bag
    return write_string_bag(tmp_path / "small", "/chatter", n=3)


@pytest.mark.parametrize("args", [["bag", "info"], ["bag", "info", "--json"]])
def test_closed_pipe_ends_quietly(small_bag, args):
    """`gargaml bag info B | head -3`: the reader leaves before the output is written; no
    traceback, exit 141 (128 + SIGPIPE) like coreutils."""
    proc = subprocess.Popen([sys.executable, "-m", "gargaml_learner.cli", *args, str(small_bag)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # before the command has imported anything, let alone printed
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 141, err
    assert "Traceback" not in err and "BrokenPipeError" not in err, err


def test_train_line_says_which_precision_auto_chose():
    """`[train]`'s first line names the precision the updates run at, and why where `auto` chose it
    (bf16 is emulated, 20x slower, on CPUs without AMX or AVX512-BF16)."""
    from gargaml_learner.ros.train_session import precision_label
    assert precision_label("float32", "float32") == "float32"
    assert precision_label("bfloat16", "bfloat16") == "bfloat16"
    assert precision_label("auto", "float32") == "float32 (auto: no native bf16 on this CPU)"
    assert precision_label("auto", "bfloat16") == "bfloat16 (auto: native bf16 on this CPU)"


def test_run_yaml_records_the_precision_and_update_path_that_ran(tmp_path):
    """run.yaml's `execution` says what ran, not what was asked: `precision: auto` resolved for
    this CPU and the update path; a resume that runs the same keeps one entry, and a change (a
    resume on another CPU) adds one from the epoch it applies to."""
    import yaml
    from train_support import TINY, run_gargaml

    from gargaml_learner.core.sac import resolve_precision
    from gargaml_learner.ros.train_session import execution_history
    res = run_gargaml("train", "--in-process", "--epochs", "1", "--run-dir", "runs/ex", "--no-bag",
                      "--set", "precision=auto", "--set", "sac_update=manual", *TINY, cwd=tmp_path)
    assert res.rc == 0, res.out
    ran = [{"from_epoch": 0, "precision": resolve_precision("auto"), "sac_update": "manual"}]
    assert yaml.safe_load((tmp_path / "runs/ex/run.yaml").read_text())["execution"] == ran
    assert yaml.safe_load((tmp_path / "runs/ex/config.yaml").read_text())["precision"] == "auto"  # as asked
    res = run_gargaml("train", "--resume", "runs/ex", "--epochs", "2", "--no-progress", cwd=tmp_path)
    assert res.rc == 0, res.out
    assert yaml.safe_load((tmp_path / "runs/ex/run.yaml").read_text())["execution"] == ran
    other = {"precision": "bfloat16", "sac_update": "manual"}
    assert execution_history(ran, 2, other) == [*ran, {"from_epoch": 2, **other}]
