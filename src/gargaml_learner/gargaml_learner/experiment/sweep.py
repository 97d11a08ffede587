"""A sweep on disk: the working directory (run directories, logs, manifest) and the results folder.

    experiments/<name>/manifest.yaml        the sweep's definition and every run's state and attempts
    experiments/<name>/runs/<run>/          `gargaml train --run-dir` (config, metrics, checkpoints, run.yaml)
    experiments/<name>/bags/<run>/          the run's bag (only with --bags)
    experiments/<name>/logs/<run>.log       the train process's output, every attempt appended
    experiments/<name>/locks/               held by the runner and its train processes (flock)
    experiments/<name>/code/<commit>/       the pinned commit's code, a detached git worktree (pin.py)
    experiments/<name>/superseded/          run directories of another configuration or code, moved aside

    results/<name>/sweep.yaml               the definition: experiment, code_commit, options, run specs (committed)
    results/<name>/<run>/metrics.csv        a copy of the finished run's per-epoch metrics (committed)
    results/<name>/<run>/config.yaml        its effective config
    results/<name>/<run>/run.json           code_commit, command, attempts, wall time, machine
    results/<name>/<run>/init.pt            of a pre-training run: what its fine-tuning runs start from (inits.py)
    results/<name>/superseded/<run>-<UTC>/  results of another configuration or code, moved aside
    results/<name>/{stats,curves,...}       statistics and figures (experiment/report.py)

A run is finished when its metrics reach the planned epoch count, its train
process exited 0, and it ran the plan: its saved config.yaml is the run's fully
resolved config (UNCOMPARED_KEYS aside) and it ran the sweep's pinned code. That
holds in the working directory (the manifest says so) or in the results folder
(a fresh checkout, another session). Finished runs are never run again; a run
with a checkpoint of the plan continues with `gargaml train --resume`. Results
and run directories of another configuration or code are stale: run again, the
old ones moved to superseded/ (never deleted).
"""
from __future__ import annotations

import json
import os
import platform
import shutil
import subprocess
import sys
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

import yaml

from ..files import write_atomic
from ..metrics_csv import read_metrics
from ..safe_yaml import YamlError, read_yaml_file
from .spec import RunSpec

MANIFEST = "manifest.yaml"
DEFINITION = "sweep.yaml"
RESULT_FILES = ("metrics.csv", "config.yaml", "policy.pt", "run.json")   # policy.pt: the actor and normaliser
INIT_FILE = "init.pt"   # of a run that others fine-tune from: its networks and normaliser (inits.py)
RESULTS, RUN_DIR = "results", "run directory"   # the two places a run's config and code are read from
SUPERSEDED = "superseded"
DIRTY = "-dirty"   # a code_commit suffix: the run imported a working tree with uncommitted changes
# Config keys that differ between two runs of one plan, so a saved config is compared without them:
#   init_checkpoint  the absolute path of the init run's checkpoint on the machine that ran it; the init
#                    run's name (the spec's init_from) is compared instead (config_differences)
#   progress         the tqdm bar: the runner passes --no-progress, the plan has load_config's default
#   epochs           a run extended with `--resume --epochs N` keeps its first count in config.yaml;
#                    its metrics.csv must reach the planned count instead (more is fine)
UNCOMPARED_KEYS = ("init_checkpoint", "progress", "epochs")
_ABSENT = object()   # a key one of two configs lacks (the code that wrote it had no such key)


class SweepError(Exception):
    """A user error: printed as `error: ...`, exit code 2."""


def utc_now() -> str:
    return datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")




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


def short_commit(commit: str | None) -> str:
    """A commit for messages: its first 12 digits (and -dirty); None: 'unrecorded'."""
    if not commit:
        return "unrecorded"
    return commit.removesuffix(DIRTY)[:12] + (DIRTY if commit.endswith(DIRTY) else "")


def utc_stamp() -> str:
    return datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")


def init_run_of(checkpoint: str | None) -> str | None:
    """The run whose checkpoint a config's init_checkpoint names (<sweep>/runs/<run>/checkpoints/last.pt)."""
    return Path(checkpoint).parent.parent.name if checkpoint else None


def config_differences(saved: dict, planned: dict, init_from: str | None) -> list[str]:
    """'key saved -> planned' for each key of either config whose values differ, UNCOMPARED_KEYS
    aside (keys both have first); the init is compared by run name."""
    def show(v):
        return "(absent)" if v is _ABSENT else "null" if v is None else str(v)
    keys = [k for k in dict.fromkeys([*planned, *saved]) if k not in UNCOMPARED_KEYS]
    differ = [k for k in keys if saved.get(k, _ABSENT) != planned.get(k, _ABSENT)]
    differ.sort(key=lambda k: k not in saved or k not in planned)   # stable: value changes first
    out = [f"{k} {show(saved.get(k, _ABSENT))} -> {show(planned.get(k, _ABSENT))}" for k in differ]
    ran_init = init_run_of(saved.get("init_checkpoint"))
    if ran_init != init_from:
        out.insert(0, f"init {ran_init or 'scratch'} -> {init_from or 'scratch'}")
    return out


@dataclass
class Mismatch:
    """How a run's saved config and code differ from the plan (false when they do not)."""

    config: list[str]                          # config_differences
    code: tuple[str | None, str] | None = None  # (the code_commit it ran, the sweep's pin)

    def __bool__(self) -> bool:
        return bool(self.config or self.code)

    def describe(self, max_keys: int = 6) -> str:
        keys = self.config[:max_keys] + ([f"+{len(self.config) - max_keys} more"]
                                         if len(self.config) > max_keys else [])
        parts = [f"configuration ({', '.join(keys)})"] if keys else []
        if self.code:
            parts.append(f"code version ({short_commit(self.code[0])} -> {short_commit(self.code[1])})")
        return "another " + " and ".join(parts)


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
                 runs: list[RunSpec], options: dict, code_commit: str | None = None) -> None:
        self.name, self.experiment = name, experiment
        self.code_commit = code_commit      # the pin (pin.py); None: unknown, code not compared
        self.work_dir, self.results_dir = Path(work_dir), Path(results_dir)
        self.runs = {r.name: r for r in runs}
        if len(self.runs) != len(runs):
            raise SweepError("two runs of the sweep have the same name")
        self.options = options
        self.state: dict[str, dict] = {}
        self._planned: dict[str, dict] = {}
        # False where this process runs other code than the pin (`status` without the pinned worktree):
        # its presets are not the plan's, so only the code is compared
        self.compare_config = True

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
        return {"experiment": self.experiment, "name": self.name, "code_commit": self.code_commit,
                "options": self.options,
                "runs": [r.to_dict() for r in self.runs.values()]}

    def write_definition(self) -> None:
        write_atomic(self.results_dir / DEFINITION, yaml.safe_dump(self.definition(), sort_keys=False))

    def save(self) -> None:
        doc = {**self.definition(), "results_dir": str(self.results_dir.resolve()), "updated": utc_now(),
               "state": self.state}
        write_atomic(self.work_dir / MANIFEST, yaml.safe_dump(doc, sort_keys=False))

    # ------------------------------------------------------------------ run states
    def planned_config(self, name: str) -> dict:
        if name not in self._planned:
            self._planned[name] = self.runs[name].config()
        return self._planned[name]

    def mismatch(self, name: str, place: str) -> Mismatch:
        """How the config and code of the run's results (RESULTS) or run directory (RUN_DIR)
        differ from the plan: config.yaml against the resolved config, the code_commit it ran
        (run.json; the manifest for a run directory) against the sweep's pin."""
        folder = self.result_dir(name) if place == RESULTS else self.run_dir(name)
        saved = load_yaml(folder / "config.yaml")
        if not self.compare_config:
            config = []
        elif saved:
            config = config_differences(saved, self.planned_config(name), self.runs[name].init_from)
        else:
            config = [f"no config.yaml in {folder}"]
        ran = (read_json(folder / "run.json").get("code_commit") if place == RESULTS
               else self.state.get(name, {}).get("code_commit"))
        code = None if self.code_commit is None or ran == self.code_commit else (ran, self.code_commit)
        return Mismatch(config, code)

    def has_results(self, name: str) -> bool:
        return any((self.result_dir(name) / f).is_file() for f in RESULT_FILES)

    def is_finished(self, name: str) -> bool:
        """Complete metrics of the plan's config and code, in the results folder or the run directory."""
        spec = self.runs[name]
        if completed_epochs(self.result_dir(name) / "metrics.csv") >= spec.planned_epochs and \
                (self.result_dir(name) / "run.json").is_file() and not self.mismatch(name, RESULTS):
            return True
        return (self.state.get(name, {}).get("status") == "done"
                and completed_epochs(self.run_dir(name) / "metrics.csv") >= spec.planned_epochs
                and not self.mismatch(name, RUN_DIR))

    def has_checkpoint(self, name: str) -> bool:
        """A checkpoint of the plan (config and code): one to resume, or to fine-tune from."""
        return self.checkpoint(name).is_file() and not self.mismatch(name, RUN_DIR)

    def stale_notes(self, name: str) -> list[str]:
        """For an unfinished run, one line per place holding it from another configuration or code."""
        if self.is_finished(name):
            return []
        notes = []
        if self.has_results(name) and (m := self.mismatch(name, RESULTS)):
            notes.append(f"{self.name}/{name}: results from {m.describe()}: will run again; the old results "
                         f"are kept in {self.results_dir / SUPERSEDED}/ when the new ones land")
        if self.checkpoint(name).is_file() and (m := self.mismatch(name, RUN_DIR)):
            notes.append(f"{self.name}/{name}: its run directory holds a checkpoint from {m.describe()}: starts "
                         f"again; the old run directory is kept in {self.work_dir / SUPERSEDED}/")
        return notes

    def is_stale(self, name: str) -> bool:
        return bool(self.stale_notes(name))

    def start_mode(self, name: str) -> str:
        """How an unfinished run starts: 'resume' (it has a checkpoint) or 'new' (from scratch)."""
        return "resume" if self.has_checkpoint(name) else "new"

    def record(self, name: str, **fields) -> None:
        self.state.setdefault(name, {"status": "pending", "attempts": []}).update(fields)
        self.save()

    def add_attempt(self, name: str, attempt: dict) -> None:
        self.state[name].setdefault("attempts", []).append(attempt)
        self.save()

    # ------------------------------------------------------------------ superseded
    @staticmethod
    def supersede(path: Path, root: Path) -> Path:
        """Move `path` to root/superseded/<name>-<UTC time>/ (kept, never deleted); returns it."""
        dest = root / SUPERSEDED / f"{path.name}-{utc_stamp()}"
        n = 1
        while dest.exists():
            dest, n = root / SUPERSEDED / f"{path.name}-{utc_stamp()}-{n}", n + 1
        dest.parent.mkdir(parents=True, exist_ok=True)
        os.replace(path, dest)
        return dest

    def supersede_results(self, name: str) -> Path | None:
        """Before publishing: move results of another configuration or code aside (where to, or None)."""
        if self.has_results(name) and self.mismatch(name, RESULTS):
            return self.supersede(self.result_dir(name), self.results_dir)
        return None

    def supersede_run_dir(self, name: str) -> Path | None:
        """Before a fresh start: move a run directory holding a checkpoint of another configuration
        or code aside, with its bag (where to, or None)."""
        if not (self.checkpoint(name).is_file() and self.mismatch(name, RUN_DIR)):
            return None
        dest = self.supersede(self.run_dir(name), self.work_dir)
        if self.bag_dir(name).exists():
            os.replace(self.bag_dir(name), dest.with_name(dest.name + "-bag"))
        return dest

    # ------------------------------------------------------------------ results
    def publish(self, name: str) -> list[Path]:
        """Copy a finished run's small files into the results folder; returns the paths written."""
        src, dst = self.run_dir(name), self.result_dir(name)
        dst.mkdir(parents=True, exist_ok=True)
        for f in RESULT_FILES[:-1]:   # run.json is written below
            if (src / f).is_file() or f == "metrics.csv":
                shutil.copyfile(src / f, dst / f"{f}.tmp")
                os.replace(dst / f"{f}.tmp", dst / f)
        rows = read_metrics(src / "metrics.csv")
        attempts = self.state.get(name, {}).get("attempts", [])
        spec = self.runs[name]
        info = {"name": name, "experiment": self.experiment, "sweep": self.name,
                "code_commit": self.state.get(name, {}).get("code_commit"), "spec": spec.to_dict(),
                "epochs": len(rows), "env_steps": _int(rows[-1].get("env_steps")) if rows else None,
                "train_wall_time_s": _float(rows[-1].get("wall_time_s")) if rows else None,
                "process_wall_time_s": round(sum(a.get("wall_s") or 0.0 for a in attempts), 2),
                "final_test_success": _float(rows[-1].get("test_success")) if rows else None,
                # how the updates ran (resolved precision, update path): gargaml train's run.yaml
                "execution": load_yaml(src / "run.yaml").get("execution"),
                "finished": utc_now(), "attempts": attempts, "machine": machine_info()}
        write_atomic(dst / "run.json", json.dumps(info, indent=1))
        written = [dst / f for f in RESULT_FILES if (dst / f).is_file()]
        if self.is_init(name):   # what its fine-tuning runs start from, where a fresh machine finds it
            from ..core.checkpoint import CheckpointError, save_init   # torch: only where a run lands
            try:
                written.append(save_init(self.checkpoint(name), dst / INIT_FILE, results_finished=info["finished"]))
            except CheckpointError as e:   # its fine-tuning runs still start from the checkpoint while it is here
                print(f"[experiment] warning: {name}: no {INIT_FILE} ({e})", file=sys.stderr, flush=True)
        return written

    def is_init(self, name: str) -> bool:
        """Whether a run of the plan fine-tunes from run ``name``."""
        return any(spec.init_from == name for spec in self.runs.values())


def load_yaml(path: Path) -> dict:
    """A YAML file's mapping through the bounded reader (no aliases, 1 MiB at most); {} when
    it is missing, damaged or not a mapping."""
    try:
        doc = read_yaml_file(path)
    except (OSError, YamlError):
        return {}
    return doc if isinstance(doc, dict) else {}


def read_json(path: Path) -> dict:
    try:
        doc = json.loads(Path(path).read_text())
    except (OSError, ValueError):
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
