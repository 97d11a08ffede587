"""Finished runs of another sweep taken over as they are: `gargaml experiment ... --reuse results/<other>`.

Two sweeps often plan the same run under two names: experiment 2's SAC+HER from
scratch on FetchPush, seed 101, is experiment 1's SAC+HER on FetchPush, seed 101.
Training it twice costs the CPU time of the run and gives the same numbers. A run
of the other sweep is reused when it is the same run:

  - the same `gargaml train` arguments (RunSpec.train_args: algorithm, seed, task(s),
    preset, epochs, --set overrides, goal splits), and no init checkpoint in either;
  - the same code: its run.json's code_commit is this sweep's pin (a clean commit);
  - the same simulator mode: every attempt in-process, or every attempt over ROS,
    as this invocation runs;
  - finished: its metrics reach the epochs it planned, and its results are complete
    (metrics.csv, config.yaml, policy.pt, run.json).

The same arguments at the same commit resolve to the same config, so the pinned
driver then finds the copy finished exactly as if it had run it (it compares the
copied config.yaml with its plan, and runs it again where they differ). The copy
lands in results/<this sweep>/<run>/ with the source's files byte for byte; its
run.json keeps the source's attempts, wall time and machine, and names the source
in `reused_from`. A run that has results here already is never touched.
"""
from __future__ import annotations

import json
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

from .spec import RunSpec
from .sweep import DIRTY, RESULT_FILES, completed_epochs, read_json, short_commit, utc_now
from ..files import write_atomic

IN_PROCESS_FLAG = "--in-process"


@dataclass
class Reuse:
    """Run `name` of this sweep is the finished run `source` (results/<other>/<run>) of another."""

    name: str
    source: Path
    info: dict          # the source's run.json
    planned_epochs: int


def _spec(info: dict) -> RunSpec | None:
    try:
        return RunSpec.from_dict(info["spec"])
    except (KeyError, TypeError, ValueError):
        return None     # no spec, or one another version of the runner wrote


def simulator_mode(info: dict) -> bool | None:
    """True: every attempt ran in-process; False: every one over ROS; None: mixed or none recorded."""
    modes = {IN_PROCESS_FLAG in (a.get("command") or []) for a in info.get("attempts") or []
             if isinstance(a, dict)}
    return modes.pop() if len(modes) == 1 else None


def finished_runs(source: Path) -> list[tuple[Path, dict, RunSpec]]:
    """The source folder's runs with a run.json, a spec and complete results, finished as they planned."""
    out = []
    for folder in sorted(p for p in Path(source).iterdir() if p.is_dir()):
        info = read_json(folder / "run.json")
        spec = _spec(info)
        if spec is None or not all((folder / f).is_file() for f in RESULT_FILES):
            continue
        if spec.planned_epochs > 0 and completed_epochs(folder / "metrics.csv") >= spec.planned_epochs:
            out.append((folder, info, spec))
    return out


def same_run(planned: RunSpec, source: RunSpec) -> bool:
    """Whether two specs train the same run: the same `gargaml train` arguments, no init in either."""
    return planned.init_from is None and source.init_from is None and planned.train_args() == source.train_args()


def find_reusable(runs: list[RunSpec], results_dir: Path, sources: list[Path], code_commit: str,
                  in_process: bool) -> list[Reuse]:
    """For each planned run with no results in ``results_dir``: the first finished run of ``sources``
    that is the same run, ran ``code_commit`` (never a dirty working tree) and the same simulator mode."""
    if code_commit.endswith(DIRTY):
        return []
    candidates = [c for source in sources for c in finished_runs(source)]
    found = []
    for spec in runs:
        if (Path(results_dir) / spec.name).exists():
            continue
        for folder, info, src_spec in candidates:
            if Path(folder).resolve() == (Path(results_dir) / spec.name).resolve():
                continue
            if (info.get("code_commit") == code_commit and simulator_mode(info) is in_process
                    and same_run(spec, src_spec)):
                found.append(Reuse(spec.name, folder, info, src_spec.planned_epochs))
                break
    return found


def copy_reused(reuse: Reuse, spec: RunSpec, results_dir: Path, sweep: str, experiment: str) -> list[Path]:
    """Copy the source's result files into results_dir/<run>/ (byte for byte; run.json renamed to this
    sweep's run, with `reused_from`); returns the paths written. The folder appears whole or not at all."""
    dst = Path(results_dir) / spec.name
    tmp = Path(results_dir) / f".{spec.name}.reuse.tmp"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    for f in RESULT_FILES:
        if f != "run.json":
            shutil.copyfile(reuse.source / f, tmp / f)
    info = {**reuse.info, "name": spec.name, "experiment": experiment, "sweep": sweep,
            "spec": {**spec.to_dict(), "planned_epochs": reuse.planned_epochs},
            "reused_from": f"{reuse.source.parent.name}/{reuse.source.name}", "reused": utc_now()}
    write_atomic(tmp / "run.json", json.dumps(info, indent=1))
    os.replace(tmp, dst)
    return [dst / f for f in RESULT_FILES]


def describe(reuse: Reuse) -> str:
    return (f"{reuse.name} from {reuse.source.parent.name}/{reuse.source.name} (the same run: same arguments, "
            f"code {short_commit(reuse.info.get('code_commit'))}, {reuse.planned_epochs} epochs)")
