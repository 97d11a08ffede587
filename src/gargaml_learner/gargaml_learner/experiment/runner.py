"""Runs a sweep's `gargaml train` processes: parallel, isolated, resumable.

- Up to `jobs` train processes at once (default: the core count). Each gets its
  own ROS_DOMAIN_ID (claimed with a lock file, so concurrent sweeps and runs on
  the machine do not share one) and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, and
  its simulator its own namespace (/exp_<run>): no run sees another's simulator.
- A run whose init (`init_from`) is not finished waits for it. An init's results
  carry init.pt (what a fine-tuning run reads of its checkpoint), from which the
  driver gives a fresh machine the checkpoint back before the runner starts
  (inits.py); if the init is finished but neither is here (results from before
  init.pt), the init is run again first.
- Finished runs are skipped; a run with a checkpoint continues with
  `gargaml train --resume` (after a killed sweep, a crash, a reboot); one without
  starts again in a clean directory. Results and checkpoints of another
  configuration or code version are stale (sweep.py): those runs start again and
  the old results / run directory are moved to superseded/, not deleted.
- Every train process runs the sweep's pinned code: the driver runs from the
  pinned worktree already (pin.py) and the processes inherit its PYTHONPATH.
- The train processes die with the runner: they get SIGTERM when it dies (Linux
  parent-death signal), stop at a safe point and keep their checkpoint. Each
  holds its run's lock until it has exited, so a rerun started at once waits for
  them instead of running a run twice.
- Ctrl-C / SIGTERM stop every run at a safe point; rerun the same command to continue.
- As each run finishes, its metrics are copied into the results folder (and
  committed with --commit); while it runs, its metrics rows go to TensorBoard
  event files in its run directory.
"""
from __future__ import annotations

import fcntl
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from gargaml_common.stop_signals import StopSignals

from .spec import RunSpec
from .sweep import Sweep, completed_epochs, git_commit, load_yaml, short_commit, utc_now

DOMAIN_IDS = range(1, 102)   # ROS 2's usable domain ids on Linux with the default port mapping


def log(msg: str) -> None:
    print(f"[experiment] {msg}", flush=True)


# ---------------------------------------------------------------------------- locks
def try_lock(path: Path):
    """An open fd holding an exclusive flock on path, or None if someone else holds it."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return None
    os.ftruncate(fd, 0)
    os.write(fd, f"{os.getpid()}\n".encode())
    return fd


class DomainPool:
    """ROS domain ids claimed through lock files in a machine-wide directory."""

    def __init__(self, directory: Path | None = None) -> None:
        self.directory = Path(directory or Path(tempfile.gettempdir()) / "gargaml-ros-domains")
        own = os.environ.get("ROS_DOMAIN_ID")
        self.avoid = {int(own)} if own and own.isdigit() else set()

    def acquire(self) -> tuple[int, int]:
        ids = [d for d in DOMAIN_IDS if d not in self.avoid]
        start = random.randrange(len(ids))
        for d in ids[start:] + ids[:start]:
            fd = try_lock(self.directory / f"{d}.lock")
            if fd is not None:
                return d, fd
        raise RuntimeError(f"every ROS domain id of {DOMAIN_IDS} is in use (locks in {self.directory})")


def _load_prctl():
    try:
        import ctypes
        return ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):   # not Linux: the run locks still prevent double runs
        return None


_PRCTL = _load_prctl()   # looked up here, not in the forked child (no imports between fork and exec)


def _die_with_parent() -> None:
    """preexec_fn: SIGTERM this child when the runner dies (prctl PR_SET_PDEATHSIG = 1)."""
    if _PRCTL is not None:
        _PRCTL(1, signal.SIGTERM)


# ---------------------------------------------------------------------------- jobs
@dataclass
class Job:
    spec: RunSpec
    proc: subprocess.Popen
    mode: str
    domain: int
    fds: list
    log_file: object
    started: float
    attempt: dict
    last_epochs: int = 0


@dataclass
class RunnerOptions:
    jobs: int = 0                  # 0: os.cpu_count()
    in_process: bool = False
    bags: bool = False
    commit: bool = False
    tensorboard: bool = True
    sim_timeout: float | None = None
    stop_timeout: float = 60.0
    poll_s: float = 0.5
    extra_env: dict = field(default_factory=dict)


class Runner:
    def __init__(self, sweep: Sweep, options: RunnerOptions) -> None:
        self.sweep, self.opt = sweep, options
        self.jobs = options.jobs or os.cpu_count() or 1
        self.domains = DomainPool()
        self.running: dict[str, Job] = {}
        self.failed: dict[str, str] = {}
        self._signals: StopSignals | None = None  # SIGINT / SIGTERM while run() runs
        self._stopping = False
        self.waiting_reported: set[str] = set()
        self.started_runs = 0
        self.finished_now: list[str] = []

    # ------------------------------------------------------------------ planning
    def needed(self) -> list[str]:
        """Runs to execute, in order: unfinished runs, plus finished inits whose checkpoint an
        unfinished fine-tuning run needs but that is gone."""
        sweep = self.sweep
        todo = [n for n in sweep.runs if not sweep.is_finished(n)]
        rerun = []
        for n in todo:
            init = sweep.runs[n].init_from
            if init and sweep.is_finished(init) and not sweep.has_checkpoint(init) and init not in rerun:
                rerun.append(init)
        for init in rerun:
            log(f"{init} is finished but its checkpoint is not here (only its metrics are): running it again "
                f"to get the initialisation its fine-tuning runs need")
            self.sweep.record(init, status="rerun")
        return [n for n in sweep.runs if n in set(todo) | set(rerun)]

    def ready(self, name: str, todo: list[str]) -> bool:
        init = self.sweep.runs[name].init_from
        if init is None:
            return True
        if init in self.failed:
            return False
        return init not in todo and init not in self.running and self.sweep.has_checkpoint(init)

    # ------------------------------------------------------------------ commands
    def command(self, spec: RunSpec, mode: str) -> list[str]:
        sweep = self.sweep
        run_dir = sweep.run_dir(spec.name)
        cmd = [sys.executable, "-m", "gargaml_learner.cli", "train"]
        if mode == "resume":
            cmd += ["--resume", str(run_dir)]
            saved = load_yaml(run_dir / "config.yaml").get("epochs")
            if not isinstance(saved, int) or spec.planned_epochs >= saved:
                cmd += ["--epochs", str(spec.planned_epochs)]
        else:
            cmd += [*spec.train_args(), "--run-dir", str(run_dir)]
            if spec.init_from:
                cmd += ["--init", str(sweep.checkpoint(spec.init_from).resolve())]
            if self.opt.bags and not self.opt.in_process:
                cmd += ["--bag-dir", str(sweep.bag_dir(spec.name))]
            elif not self.opt.bags:
                cmd += ["--no-bag"]
        if self.opt.in_process:
            cmd += ["--in-process"]
        else:
            cmd += ["--sim-namespace", sim_namespace(sweep.name, spec.name)]
        if self.opt.sim_timeout is not None:
            cmd += ["--sim-timeout", str(self.opt.sim_timeout)]
        if not self.opt.tensorboard:
            cmd += ["--no-tensorboard"]  # `gargaml train` writes the events next to metrics.csv
        return cmd + ["--no-progress"]

    def prepare(self, name: str) -> str:
        """With the run's lock held: how it starts ('new' or 'resume'); for 'new', a clean run
        directory (one of another configuration or code moved to superseded/ first)."""
        sweep = self.sweep
        mode = sweep.start_mode(name)
        if mode == "new":
            moved = sweep.supersede_run_dir(name)   # a checkpoint of another config or code: kept aside
            if moved:
                log(f"{name}: moved its run directory of another configuration or code to {moved}")
            # a run that died in its first epoch, or a finished one run again: a clean directory
            for d in (sweep.run_dir(name), sweep.bag_dir(name)):
                if d.exists():
                    shutil.rmtree(d)
        return mode

    def claim(self, name: str):
        """The run's lock fd, or None (said once) while an earlier process of it still holds it."""
        run_lock = try_lock(self.sweep.lock_path(name))
        if run_lock is None and name not in self.waiting_reported:
            log(f"{name}: a process of an earlier sweep still holds it ({self.sweep.lock_path(name)}); waiting")
            self.waiting_reported.add(name)
        return run_lock

    def start(self, name: str) -> bool:
        """Start one run; False if an earlier process of it still holds its lock."""
        sweep, spec = self.sweep, self.sweep.runs[name]
        run_lock = self.claim(name)
        if run_lock is None:
            return False
        mode = self.prepare(name)
        domain, domain_fd = self.domains.acquire()
        cmd = self.command(spec, mode)
        env = run_env(domain, self.opt.extra_env)
        sweep.log_path(name).parent.mkdir(parents=True, exist_ok=True)
        log_file = open(sweep.log_path(name), "ab")
        done_before = completed_epochs(sweep.run_dir(name) / "metrics.csv") if mode == "resume" else 0
        header = (f"=== {utc_now()} {mode} ({'epoch ' + str(done_before) + ' -> ' if mode == 'resume' else ''}"
                  f"{spec.planned_epochs} epochs) code {short_commit(sweep.code_commit)} ROS_DOMAIN_ID={domain}: "
                  f"{' '.join(cmd)}\n")
        log_file.write(header.encode())
        log_file.flush()
        try:
            proc = subprocess.Popen(cmd, stdout=log_file, stderr=subprocess.STDOUT, env=env, start_new_session=True,
                                    pass_fds=(run_lock, domain_fd), preexec_fn=_die_with_parent)
        except OSError:
            log_file.close()
            for fd in (run_lock, domain_fd):
                os.close(fd)
            raise
        attempt = {"start": utc_now(), "mode": mode, "from_epoch": done_before, "domain": domain,
                   "pid": proc.pid, "command": cmd[2:]}
        sweep.record(name, status="running", code_commit=sweep.code_commit)   # what the run dir's code is
        sweep.add_attempt(name, attempt)
        self.running[name] = Job(spec, proc, mode, domain, [run_lock, domain_fd], log_file, time.monotonic(),
                                 attempt)
        self.started_runs += 1
        log(f"start {name} ({'resume at epoch ' + str(done_before) if mode == 'resume' else 'new'}, "
            f"{spec.planned_epochs} epochs, ROS_DOMAIN_ID {domain}"
            + ("" if self.opt.in_process else f", simulator {sim_namespace(sweep.name, name)}") + ")")
        return True

    # ------------------------------------------------------------------ finishing
    def reap(self, name: str, job: Job, rc: int) -> None:
        wall = time.monotonic() - job.started
        job.attempt.update(end=utc_now(), exit=rc, wall_s=round(wall, 2))
        job.log_file.close()
        for fd in job.fds:
            os.close(fd)
        del self.running[name]
        self.settle(name, rc, wall)

    def settle(self, name: str, rc: int, wall: float) -> None:
        """A run's process has ended with `rc`: publish (and commit) it if finished, else record why not."""
        sweep, spec = self.sweep, self.sweep.runs[name]
        epochs = completed_epochs(sweep.run_dir(name) / "metrics.csv")
        if rc == 0 and epochs >= spec.planned_epochs:
            sweep.record(name, status="done", epochs=epochs)
            old = sweep.supersede_results(name)
            if old:
                log(f"{name}: moved its results of another configuration or code to {old}")
                written = [p for p in sorted(old.iterdir()) if p.is_file()]
            else:
                written = []
            written += sweep.publish(name)
            self.finished_now.append(name)
            rows_note = _final_note(sweep.run_dir(name) / "metrics.csv")
            log(f"done {name} in {wall:.1f} s ({epochs} epochs{rows_note})")
            if self.opt.commit:
                why = git_commit([*written, sweep.results_dir / "sweep.yaml"],
                                 f"results: {sweep.name}/{name} ({epochs} epochs)")
                if why:
                    log(f"warning: could not commit {name}'s results: {why}")
        elif self.stop_requested:
            sweep.record(name, status="interrupted", epochs=epochs)
            log(f"stopped {name} at epoch {epochs}/{spec.planned_epochs} (exit {rc}); rerun to continue")
        else:
            tail = _tail(sweep.log_path(name))
            why = f"exit code {rc}" + ("" if rc else f" with {epochs}/{spec.planned_epochs} epochs")
            sweep.record(name, status="failed", epochs=epochs, error=why)
            self.failed[name] = why
            log(f"FAILED {name}: {why}; log {sweep.log_path(name)}:\n{tail}")

    # ------------------------------------------------------------------ the loop
    def run(self) -> int:
        sweep = self.sweep
        todo = self.needed()
        finished = [n for n in sweep.runs if n not in todo]
        log(f"sweep {sweep.name} ({sweep.experiment}): {len(sweep.runs)} runs, {len(finished)} finished, "
            f"{len(todo)} to run; {self.concurrency()}; work dir {sweep.work_dir}, results {sweep.results_dir}")
        for n in finished:
            log(f"skip {n} (finished)")
            if sweep.state.get(n, {}).get("status") != "done":
                # finished from its results alone (a fresh machine, or another machine's commit):
                # say so in the manifest, as `status` does
                sweep.record(n, status="done", epochs=completed_epochs(sweep.result_dir(n) / "metrics.csv"),
                             done_from="results")
        for n in todo:
            for note in sweep.stale_notes(n):
                log(note)
        t0 = time.monotonic()
        with StopSignals(second_raises=True) as self._signals:  # a second signal stops at once
            try:
                while (todo or self.running) and not self.stop_requested:
                    todo = self._step(todo)
            finally:
                self._stop_running()
        self._stopping = self.stop_requested  # the handlers are gone after the with: keep the request
        self._signals = None
        elapsed = time.monotonic() - t0
        if self.stop_requested:
            log(f"interrupted after {elapsed:.1f} s; rerun the same command to continue (finished runs are kept)")
            return 130
        log(f"sweep {sweep.name}: {len(self.finished_now)} run(s) finished in {elapsed:.1f} s"
            + (f"; FAILED: {', '.join(f'{k} ({v})' for k, v in self.failed.items())}" if self.failed else ""))
        return 1 if self.failed else 0

    def _step(self, todo: list[str]) -> list[str]:
        """Reap finished runs, skip those whose init failed, start what may start; the runs still to do."""
        sweep = self.sweep
        for name in self.collect():
            todo = [n for n in todo if n != name] if name not in self.failed else todo
        todo = [n for n in todo if n not in self.failed]
        blocked = [n for n in todo if sweep.runs[n].init_from in self.failed]
        for n in blocked:
            reason = f"its init {sweep.runs[n].init_from} failed"
            self.failed[n] = reason
            sweep.record(n, status="blocked", error=reason)
            log(f"skip {n}: {reason}")
        todo = [n for n in todo if n not in blocked]
        for name in todo:
            if len(self.running) >= self.jobs or self.stop_requested:
                break
            if name in self.running or not self.ready(name, todo):
                continue
            self.start(name)
        if todo or self.running:
            time.sleep(self.opt.poll_s)
        return todo

    def concurrency(self) -> str:
        return f"{self.jobs} at a time"

    def collect(self) -> list[str]:
        """Reap the runs whose process has ended; their names."""
        done = []
        for name, job in list(self.running.items()):
            rc = job.proc.poll()
            if rc is not None:
                self.reap(name, job, rc)
                done.append(name)
        return done

    def _stop_running(self) -> None:
        if not self.running:
            return
        log(f"stopping {len(self.running)} run(s) at a safe point ...")
        from ..ros.sim_processes import stop_process_groups
        jobs = list(self.running.items())
        self._stopping = True
        codes = stop_process_groups([j.proc for _, j in jobs], self.opt.stop_timeout)
        for (name, job), rc in zip(jobs, codes):
            self.reap(name, job, rc)

    @property
    def stop_requested(self) -> bool:
        return self._stopping or (self._signals is not None and self._signals.requested)


def run_env(domain: int, extra: dict | None = None, base: dict | None = None) -> dict:
    """The environment of a train process: its own ROS domain, DDS on this host only, one thread."""
    return dict(os.environ if base is None else base, ROS_DOMAIN_ID=str(domain),
                ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1",
                PYTHONUNBUFFERED="1", **(extra or {}))


def sim_namespace(sweep_name: str, run_name: str) -> str:
    """A ROS namespace of the run's simulator, unique on the machine for this sweep and run."""
    def clean(s: str) -> str:
        return "".join(c if c.isalnum() else "_" for c in s)
    return f"/exp_{clean(sweep_name)}_{clean(run_name)}"


def _tail(path: Path, lines: int = 15) -> str:
    try:
        text = path.read_text(errors="replace").splitlines()
    except OSError:
        return ""
    return "\n".join("    " + line for line in text[-lines:])


def _final_note(metrics: Path) -> str:
    from ..metrics_csv import read_metrics
    rows = read_metrics(metrics)
    if not rows:
        return ""
    value = rows[-1].get("test_success")
    try:
        return f", final test success {100 * float(value):.0f}%"
    except (TypeError, ValueError):
        return ""
