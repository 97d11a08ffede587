"""One precision per sweep (experiment/precision.py): a sweep whose `precision: auto` runs resolved to
another precision than this CPU's `auto` is refused before anything is written; a dry run warns."""
from __future__ import annotations

import json

import yaml

from test_experiment_pin import _in_process, _sweep_args

def _ran(folder, precision_config: str, ran: str, record: str = "run.json"):
    folder.mkdir(parents=True)
    (folder / "config.yaml").write_text(yaml.safe_dump({"precision": precision_config}))
    execution = [{"from_epoch": 0, "precision": ran, "sac_update": "compiled"}]
    if record == "run.json":
        (folder / record).write_text(json.dumps({"execution": execution}))
    else:
        (folder / record).write_text(yaml.safe_dump({"execution": execution}))


def test_a_sweep_whose_auto_runs_ran_another_precision_is_refused_here(tmp_path):
    from gargaml_learner.experiment.precision import precision_conflict
    results, runs = tmp_path / "results" / "s", tmp_path / "work" / "runs"
    _ran(results / "sac_her-Push-s1", "auto", "float32")
    _ran(results / "sac_her-Reach-s1", "float32", "float32")        # an explicit precision: never compared
    assert precision_conflict("s", [results, runs], here="float32") is None
    why = precision_conflict("s", [results, runs], here="bfloat16")
    assert why.startswith("sweep s: 1 run(s) ran `precision: auto` as float32 (s/sac_her-Push-s1), and on this "
                          "CPU auto is bfloat16"), why
    _ran(runs / "gargaml-Push-s1", "auto", "bfloat16", record="run.yaml")   # a run directory, half done
    assert "as float32 (s/sac_her-Push-s1)" in precision_conflict("s", [results, runs], here="bfloat16")
    assert "as bfloat16 (runs/gargaml-Push-s1)" in precision_conflict("s", [results, runs], here="float32")
    assert precision_conflict("s", [tmp_path / "none"], here="bfloat16") is None


def test_the_driver_refuses_before_writing_and_a_dry_run_warns(tmp_path, capsys):
    from gargaml_learner.core import sac
    other = "bfloat16" if sac.resolve_precision("auto") == "float32" else "float32"
    _ran(tmp_path / "elsewhere" / "sac_her-Push-s1", "auto", other)
    (tmp_path / "elsewhere" / "sweep.yaml").write_text("name: elsewhere\n")
    args = [*_sweep_args(tmp_path, 1), "--allow-dirty", "--reuse", str(tmp_path / "elsewhere")]
    rc, out = _in_process(capsys, *args)
    assert rc == 2 and out.startswith("error: sweep pin-tiny: 1 run(s) ran `precision: auto` as " + other), out
    assert not (tmp_path / "work").exists() and not (tmp_path / "results").exists()
    rc, out = _in_process(capsys, *args, "--dry-run")
    assert rc == 0 and "warning: sweep pin-tiny: 1 run(s)" in out and "sac_her-Reach-s1" in out, out
