"""A sweep on disk: the working directory (run directories, logs, manifest) and the results folder.

    experiments/<name>/manifest.yaml        the sweep's definition and every run's state and attempts
    experiments/<name>/runs/<run>/          `gargaml train --run-dir` (config, metrics, checkpoints, run.yaml)
    experiments/<name>/bags/<run>/          the run's bag (only with --bags)
    experiments/<name>/logs/<run>.log       the train process's output, every attempt appended
    experiments/<name>/locks/               held by the runner and its train processes (flock)

    results/<name>/sweep.yaml               the definition: experiment, options, every run's spec (committed)
    results/<name>/<run>/metrics.csv        a copy of the finished run's per-epoch metrics (committed)
    results/<name>/<run>/config.yaml        its effective config
    results/<name>/<run>/run.json           command, attempts, wall time, machine
    results/<name>/{stats,curves,...}       statistics and figures (experiment/report.py)

A run is finished when its metrics reach the planned epoch count and its train
process exited 0: in the working directory (the manifest says so) or in the
results folder (a fresh checkout, another session). Finished runs are never run
again; a run with a checkpoint continues with `gargaml train --resume`.
"""
from __future__ import annotations

import csv
import json
import os
import platform
import shutil
import subprocess
import sys
from datetime import datetime, timezone
from pathlib import Path

import yaml

from .spec import RunSpec

MANIFEST = "manifest.yaml"
DEFINITION = "sweep.yaml"
RESULT_FILES = ("metrics.csv", "config.yaml", "run.json")


class SweepError(Exception):
    """A user error: printed as `error: ...`, exit code 2."""


def utc_now() -> str:
    return datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def write_atomic(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def read_metrics(path: Path) -> list[dict]:
    """metrics.csv rows as dicts of strings ([] if missing or unreadable)."""
    try:
        with open(path, newline="") as f:
            return [row for row in csv.DictReader(f) if row.get("epoch")]
    except (OSError, csv.Error, UnicodeDecodeError):
        return []


def completed_epochs(path: Path) -> int:
    """The number of consecutive epochs 1..n in a metrics.csv."""
    n = 0
    for row in read_metrics(path):
        try:
            if int(row["epoch"]) != n + 1:
                break
        except ValueError:
            break
        n += 1
    return n


def machine_info() -> dict:
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"host": platform.node(), "cpu": cpu, "cores": os.cpu_count(), "python": sys.version.split()[0],
            "platform": platform.platform()}


class Sweep:
    def __init__(self, name: str, experiment: str, work_dir: Path, results_dir: Path,
                 runs: list[RunSpec], options: dict) -> None:
        self.name, self.experiment = name, experiment
        self.work_dir, self.results_dir = Path(work_dir), Path(results_dir)
        self.runs = {r.name: r for r in runs}
        if len(self.runs) != len(runs):
            raise SweepError("two runs of the sweep have the same name")
        self.options = options
        self.state: dict[str, dict] = {}

    # ------------------------------------------------------------------ paths
    def run_dir(self, name: str) -> Path:
        return self.work_dir / "runs" / name

    def bag_dir(self, name: str) -> Path:
        return self.work_dir / "bags" / name

    def log_path(self, name: str) -> Path:
        return self.work_dir / "logs" / f"{name}.log"

    def lock_path(self, name: str) -> Path:
        return self.work_dir / "locks" / f"{name}.lock"

    def checkpoint(self, name: str) -> Path:
        return self.run_dir(name) / "checkpoints" / "last.pt"

    def result_dir(self, name: str) -> Path:
        return self.results_dir / name

    # ------------------------------------------------------------------ definition / manifest
    def open(self, write: bool = True) -> None:
        """Check the definition against an earlier one (same runs, same settings); load the
        manifest's run states; with `write`, create the directories and write both files."""
        if write:
            for sub in ("runs", "logs", "locks"):
                (self.work_dir / sub).mkdir(parents=True, exist_ok=True)
            self.results_dir.mkdir(parents=True, exist_ok=True)
        for where in (self.results_dir / DEFINITION, self.work_dir / MANIFEST):
            earlier = load_yaml(where)
            if not earlier:
                continue
            if earlier.get("experiment") not in (None, self.experiment):
                raise SweepError(f"{where} is a sweep of experiment {earlier.get('experiment')!r}, not "
                                 f"{self.experiment!r}: use another --name")
            for d in earlier.get("runs", []) if isinstance(earlier.get("runs"), list) else []:
                mine = self.runs.get(d.get("name"))
                if mine is None:
                    continue
                theirs = RunSpec.from_dict(d).identity()
                if theirs != mine.identity():
                    diff = sorted(k for k in theirs if theirs.get(k) != mine.identity().get(k))
                    raise SweepError(
                        f"run {mine.name} of sweep {self.name!r} was defined with other settings "
                        f"({', '.join(f'{k}: {theirs.get(k)!r} -> {mine.identity().get(k)!r}' for k in diff)}) "
                        f"in {where}; use the same flags (only --epochs may change) or another --name")
            if where.name == MANIFEST:
                self.state = {k: v for k, v in (earlier.get("state") or {}).items() if isinstance(v, dict)}
        for name in self.runs:
            self.state.setdefault(name, {"status": "pending", "attempts": []})
        if write:
            self.write_definition()
            self.save()

    def definition(self) -> dict:
        return {"experiment": self.experiment, "name": self.name, "options": self.options,
                "runs": [r.to_dict() for r in self.runs.values()]}

    def write_definition(self) -> None:
        write_atomic(self.results_dir / DEFINITION, yaml.safe_dump(self.definition(), sort_keys=False))

    def save(self) -> None:
        doc = {**self.definition(), "results_dir": str(self.results_dir.resolve()), "updated": utc_now(),
               "state": self.state}
        write_atomic(self.work_dir / MANIFEST, yaml.safe_dump(doc, sort_keys=False))

    # ------------------------------------------------------------------ run states
    def is_finished(self, name: str) -> bool:
        spec = self.runs[name]
        if completed_epochs(self.result_dir(name) / "metrics.csv") >= spec.planned_epochs and \
                (self.result_dir(name) / "run.json").is_file():
            return True
        return (self.state.get(name, {}).get("status") == "done"
                and completed_epochs(self.run_dir(name) / "metrics.csv") >= spec.planned_epochs)

    def has_checkpoint(self, name: str) -> bool:
        return self.checkpoint(name).is_file()

    def start_mode(self, name: str) -> str:
        """How an unfinished run starts: 'resume' (it has a checkpoint) or 'new' (from scratch)."""
        return "resume" if self.has_checkpoint(name) else "new"

    def record(self, name: str, **fields) -> None:
        self.state.setdefault(name, {"status": "pending", "attempts": []}).update(fields)
        self.save()

    def add_attempt(self, name: str, attempt: dict) -> None:
        self.state[name].setdefault("attempts", []).append(attempt)
        self.save()

    # ------------------------------------------------------------------ results
    def publish(self, name: str) -> list[Path]:
        """Copy a finished run's small files into the results folder; returns the paths written."""
        src, dst = self.run_dir(name), self.result_dir(name)
        dst.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(src / "metrics.csv", dst / "metrics.csv.tmp")
        os.replace(dst / "metrics.csv.tmp", dst / "metrics.csv")
        if (src / "config.yaml").is_file():
            shutil.copyfile(src / "config.yaml", dst / "config.yaml.tmp")
            os.replace(dst / "config.yaml.tmp", dst / "config.yaml")
        rows = read_metrics(src / "metrics.csv")
        attempts = self.state.get(name, {}).get("attempts", [])
        spec = self.runs[name]
        info = {"name": name, "experiment": self.experiment, "sweep": self.name, "spec": spec.to_dict(),
                "epochs": len(rows), "env_steps": _int(rows[-1].get("env_steps")) if rows else None,
                "train_wall_time_s": _float(rows[-1].get("wall_time_s")) if rows else None,
                "process_wall_time_s": round(sum(a.get("wall_s") or 0.0 for a in attempts), 2),
                "final_test_success": _float(rows[-1].get("test_success")) if rows else None,
                "finished": utc_now(), "attempts": attempts, "machine": machine_info()}
        write_atomic(dst / "run.json", json.dumps(info, indent=1))
        return [dst / f for f in RESULT_FILES if (dst / f).is_file()]


def load_yaml(path: Path) -> dict:
    try:
        doc = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError):
        return {}
    return doc if isinstance(doc, dict) else {}


def _float(value):
    try:
        return float(value)
    except (TypeError, ValueError):
        return None


def _int(value):
    try:
        return int(value)
    except (TypeError, ValueError):
        return None


# ---------------------------------------------------------------------------- git
def git_commit(paths: list[Path], message: str) -> str | None:
    """`git add` + `git commit` of exactly these paths (other staged files are left alone);
    None on success, else why not (the sweep goes on either way)."""
    paths = [Path(p).resolve() for p in paths if Path(p).exists()]
    if not paths:
        return "nothing to commit"
    top = subprocess.run(["git", "-C", str(paths[0].parent), "rev-parse", "--show-toplevel"],
                         capture_output=True, text=True)
    if top.returncode != 0:
        return f"not in a git repository ({top.stderr.strip()})"
    root = top.stdout.strip()
    rel = [os.path.relpath(p, root) for p in paths]
    for attempt in range(5):            # the index lock may be held by another git command for a moment
        add = subprocess.run(["git", "-C", root, "add", "--", *rel], capture_output=True, text=True)
        if add.returncode == 0:
            commit = subprocess.run(["git", "-C", root, "commit", "-q", "-m", message, "--", *rel],
                                    capture_output=True, text=True)
            if commit.returncode == 0:
                return None
            out = (commit.stdout + commit.stderr).strip()
            if "nothing to commit" in out or "no changes added" in out:
                return None
        else:
            out = add.stderr.strip()
        if "index.lock" not in out:
            return out
        import time
        time.sleep(1.0 + attempt)
    return out
