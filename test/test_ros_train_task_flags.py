"""`gargaml train --task / --tasks`: one meaning for every algorithm, refused where it does not apply.

`--task X` trains and evaluates on X alone (mtl / gargaml: single-task, as experiment 1 runs
them); `--tasks A B` are the training tasks of mtl / gargaml and an error for sac_her. Both
used to be silently ignored by the algorithm they did not apply to (issue 24).
"""
from __future__ import annotations

import subprocess
import sys

import pytest

from gargaml_learner.cli import build_parser
from gargaml_learner.ros.train_plan import TrainError, build_config

ALL_TASKS = ("FetchReach", "FetchPush", "FetchSlide", "FetchPickAndPlace")


def _args(*argv: str):
    return build_parser("train").parse_args(["train", *argv])


def _config(*argv: str):
    return build_config(_args(*argv))


@pytest.mark.parametrize("algo", ["gargaml", "mtl"])
def test_task_trains_and_evaluates_a_multitask_algorithm_on_that_task_alone(algo):
    cfg = _config("--algo", algo, "--task", "FetchPush")
    assert cfg.algorithm == algo
    assert cfg.tasks == ["FetchPush"]
    assert cfg.evaluation_task == "FetchPush"


def test_task_of_a_preset_that_evaluates_elsewhere_still_evaluates_on_the_task():
    """paper_gargaml trains on three tasks and evaluates on FetchSlide; --task X is X only."""
    cfg = _config("--preset", "paper_gargaml", "--task", "FetchPush")  # the preset's algorithm
    assert (cfg.algorithm, cfg.tasks, cfg.evaluation_task) == ("gargaml", ["FetchPush"], "FetchPush")
    cfg = _config("--preset", "paper_sac_her", "--set", "algorithm=mtl", "--task", "FetchReach")
    assert (cfg.algorithm, cfg.tasks, cfg.evaluation_task) == ("mtl", ["FetchReach"], "FetchReach")


@pytest.mark.parametrize("algo", ["gargaml", "mtl", "sac_her"])
@pytest.mark.parametrize("task", ["FetchReach", "FetchPush"])
def test_task_gives_the_config_the_goals_experiment_runs(algo, task):
    """`gargaml train --algo A --task X` is experiment 1's run of A on X: the same resolved config."""
    from gargaml_learner.experiment.spec import goals_runs
    spec, = goals_runs([task], [algo], [101], preset="budget")
    cfg = _config("--algo", algo, "--task", task, "--preset", "budget", "--seed", "101",
                  "--train-split", "train", "--eval-split", "test")
    assert cfg.to_dict() == spec.config()


def test_eval_task_overrides_the_evaluation_task_of_task():
    cfg = _config("--algo", "gargaml", "--task", "FetchPush", "--eval-task", "FetchSlide")
    assert (cfg.tasks, cfg.evaluation_task) == (["FetchPush"], "FetchSlide")


def test_tasks_are_the_training_tasks_of_a_multitask_algorithm():
    cfg = _config("--algo", "mtl", "--tasks", "FetchReach", "FetchPush")
    assert (cfg.tasks, cfg.evaluation_task) == (["FetchReach", "FetchPush"], "FetchReach")


@pytest.mark.parametrize("tasks,hint", [
    (["FetchReach", "FetchPush"], "use --task TASK, or --algo mtl / gargaml"),
    (["FetchPush"], "use --task FetchPush"),
])
def test_tasks_for_sac_her_is_refused_naming_the_right_flag(tasks, hint):
    with pytest.raises(TrainError, match="--tasks is for mtl / gargaml") as e:
        _config("--algo", "sac_her", "--tasks", *tasks)
    assert hint in str(e.value)


def test_task_and_tasks_together_are_refused():
    with pytest.raises(TrainError, match="--task and --tasks contradict each other"):
        _config("--algo", "gargaml", "--task", "FetchPush", "--tasks", "FetchReach", "FetchPush")


@pytest.mark.parametrize("flag", ["--task", "--tasks", "--eval-task"])
def test_task_flags_list_the_valid_tasks(flag, capsys):
    with pytest.raises(SystemExit) as e:
        _args("--algo", "mtl", flag, "FetchNope")
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'FetchNope'" in err
    assert all(task in err for task in ALL_TASKS), err


@pytest.mark.parametrize("argv,needle", [
    (["--algo", "sac_her", "--tasks", "FetchReach", "FetchPush"], "error: --tasks is for mtl / gargaml"),
    (["--algo", "gargaml", "--task", "FetchPush", "--tasks", "FetchReach"], "error: --task and --tasks contradict"),
])
def test_the_command_exits_2_with_one_error_line_before_anything_starts(tmp_path, argv, needle):
    res = subprocess.run([sys.executable, "-m", "gargaml_learner.cli", "train", *argv, "--epochs", "1",
                          "--run-dir", "runs/new"], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert res.returncode == 2, res.stdout + res.stderr
    assert res.stderr.strip().splitlines() == [res.stderr.strip()] and res.stderr.startswith(needle), res.stderr
    assert not (tmp_path / "runs").exists() and not (tmp_path / "bags").exists()
