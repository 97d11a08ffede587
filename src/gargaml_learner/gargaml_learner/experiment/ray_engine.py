"""`gargaml experiment ... --ray [ADDRESS]`: the sweep's runs as Ray tasks on a Ray cluster.

The second engine of `gargaml experiment`, over the same plan (spec.py), the same
sweep directory and the same results folder (sweep.py) as the local process pool
(runner.py, the default). Only this module imports Ray, and only `--ray` imports
this module: plain `gargaml train` and the local runner never load Ray.

- **One run, one Ray core task** with 2 CPUs (the learner and its simulator). The
  task starts the same `gargaml train` command the local runner starts (Runner.command)
  as a child process on the node Ray placed it on; that process starts its
  simulator as its own child (or steps it in-process), so DDS stays on the node.
  Each train process gets a ROS_DOMAIN_ID claimed with a lock file in the node's
  /tmp (runner.DomainPool): unique per host, which is DDS's scope with
  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST.
- **Storage shared by the nodes.** The sweep directory (--sweep-dir, default
  experiments/<sweep>/) must be at the same path on every node: run directories
  with their checkpoints, logs and locks live there, and the pinned worktree
  experiments/<sweep>/code/<commit>/ too. On one machine that is a local
  directory; on a cluster an NFS / EFS / Lustre mount. The head (the driver)
  publishes a finished run from its run directory with Sweep.publish, exactly as
  the local runner does, into results/<sweep>/ on the driver's machine.
- **Fault tolerance from Ray.** A task whose worker or node dies is retried by Ray
  on another node (max_retries); a train process killed by a signal (OOM killer,
  a node shutting down) raises RunKilled, which Ray retries too (retry_exceptions).
  A retry waits for the run's lock (the dying attempt's process still holds it:
  never two processes on one run), then resumes from the last checkpoint in the
  shared run directory (`gargaml train --resume`): contiguous epochs, none repeated.
  A run that fails by itself (exit code > 0) is not retried. The driver killed:
  rerunning the command continues the sweep from the manifest, the results folder
  and the checkpoints, as with the local runner (the equivalent of Tuner.restore);
  finished runs are never repeated.
- **Pinned code from the shared worktree.** Tasks run with runtime_env
  env_vars PYTHONPATH = the driver's code (the pinned worktree's src/<package>,
  pin.py), so the Ray worker imports this module from the pin and the train
  process inherits it, byte for byte the code the local runner would run. Not
  runtime_env working_dir / py_modules: those upload a copy to every node per
  job, while the checkpoints need shared storage anyway, and a run resumed on
  another node must import the very same files. A task whose node does not see
  the pinned code fails at once (not retried) instead of running other code.
- Attempts (node, host, domain, mode, from_epoch, exit, wall_s) are appended by
  the tasks to logs/<run>.attempts.jsonl and merged into the manifest once per
  attempt id, so run.json lists every try, a retry included, and none twice.
"""
from __future__ import annotations

import json
import logging
import os
import shutil
import socket
import subprocess
import sys
import threading
import time
import uuid
from dataclasses import dataclass
from pathlib import Path

import ray

from .runner import DomainPool, Runner, RunnerOptions, _die_with_parent, log, run_env, try_lock
from .sweep import Sweep, completed_epochs, utc_now

RUN_CPUS = 2          # the learner thread and its simulator process
CONNECT_TIMEOUT_S = 60.0
LOCK_WAIT_S = 600.0   # how long a retry waits for the previous attempt's process to let go of the run


class RayUnavailable(Exception):
    """No usable Ray cluster (bad address, too few CPUs): `error: ...`, exit 2."""


class RunKilled(Exception):
    """The train process died of a signal (node going down, OOM killer): Ray retries the task."""


class NotShared(Exception):
    """The node does not see the sweep directory or the pinned code at the driver's paths (not retried)."""


# ---------------------------------------------------------------------------- the cluster
def code_paths() -> list[str]:
    """src/<package> of the code this process imports: the pinned worktree's (pin.py re-execs the
    driver from it), or the working tree with --allow-dirty."""
    import fetch_sim_node
    import gargaml_common

    import gargaml_learner
    return [str(Path(m.__file__).resolve().parents[1]) for m in (gargaml_learner, fetch_sim_node, gargaml_common)]


def runtime_env() -> dict:
    return {"env_vars": {"PYTHONPATH": os.pathsep.join(code_paths()) + os.pathsep + "${PYTHONPATH}"}}


def _reachable(address: str) -> None:
    """A quick TCP check of host:port, so that a wrong address fails in seconds, not after Ray's retries."""
    host, _, port = address.rpartition(":")
    if not host or not port.isdigit():
        raise RayUnavailable(f"--ray {address!r}: give auto, HOST:PORT, ray://HOST:PORT, or nothing "
                             "(a local cluster)")
    try:
        socket.create_connection((host, int(port)), timeout=3).close()
    except OSError as e:
        raise RayUnavailable(f"no Ray cluster at {address} ({e.strerror or e}); start one "
                             "(`ray start --head`) or check the address") from None


def _give_up(address: str | None) -> None:
    print(f"error: no answer from the Ray cluster at {address} within {CONNECT_TIMEOUT_S:.0f} s "
          "(is it a Ray head's GCS address? `ray status` on the head prints it)", file=sys.stderr, flush=True)
    os._exit(2)


def connect(address: str | None, env: dict | None = None) -> None:
    """ray.init: `address` None starts a local cluster on this machine's cores; RayUnavailable when
    it cannot connect or no node has the CPUs of one run."""
    kw = {"logging_level": logging.WARNING, "log_to_driver": False, "runtime_env": env}
    if address is None:
        cpus = os.cpu_count() or 1
        if cpus < RUN_CPUS:
            raise RayUnavailable(f"a local Ray cluster here has {cpus} CPU(s); one run needs {RUN_CPUS}")
        kw.update(num_cpus=cpus, include_dashboard=False)
    elif address.startswith("ray://"):
        hostport = address.removeprefix("ray://").split("/")[0]
        _reachable(hostport if ":" in hostport else hostport + ":10001")   # the Ray Client's default port
    elif address != "auto":
        _reachable(address)
    # ray.init retries a GCS that does not answer forever: give up after CONNECT_TIMEOUT_S
    watchdog = threading.Timer(CONNECT_TIMEOUT_S, _give_up, (address,))
    watchdog.daemon = True
    watchdog.start()
    try:
        ray.init(address=address, **kw)
    except Exception as e:  # noqa: BLE001 - Ray raises ConnectionError, RuntimeError, ValueError ...
        ray.shutdown()
        first = (str(e).strip().splitlines() or [type(e).__name__])[0]
        raise RayUnavailable(f"cannot connect to the Ray cluster at {address}: {first}") from None
    finally:
        watchdog.cancel()
    try:
        nodes = [n for n in ray.nodes() if n.get("Alive")]
        most = max((n.get("Resources", {}).get("CPU", 0) for n in nodes), default=0)
        if most < RUN_CPUS:
            raise RayUnavailable(f"the Ray cluster at {address or 'local'} has no node with {RUN_CPUS} CPUs "
                                 f"(most on one node: {most:g}); one run needs {RUN_CPUS} on one node")
    except BaseException:
        ray.shutdown()
        raise


def probe(address: str | None) -> None:
    """Connect, check, disconnect (before the driver re-execs itself from the pinned code)."""
    if address is None:     # nothing to reach: only the cores
        if (os.cpu_count() or 1) < RUN_CPUS:
            connect(None)
        return
    connect(address)
    ray.shutdown()


def disconnect() -> None:
    ray.shutdown()


def cluster_slots() -> tuple[int, int]:
    """(CPUs, runs at once) of the cluster's live nodes."""
    cpus = [int(n.get("Resources", {}).get("CPU", 0)) for n in ray.nodes() if n.get("Alive")]
    return sum(cpus), sum(c // RUN_CPUS for c in cpus)


# ---------------------------------------------------------------------------- the task
def _append(path: Path, event: dict) -> None:
    with open(path, "a") as f:
        f.write(json.dumps(event) + "\n")
        f.flush()
        os.fsync(f.fileno())


def _wait_lock(path: Path, timeout: float):
    deadline = time.monotonic() + timeout
    while True:
        fd = try_lock(path)
        if fd is not None:
            return fd
        if time.monotonic() > deadline:
            raise RunKilled(f"{path} still held after {timeout:.0f} s by an earlier process of the run")
        time.sleep(0.2)


def execute(job: dict) -> dict:
    """One attempt of one run on this node (the body of the Ray task)."""
    host = socket.gethostname()
    _check_shared(job, host)
    run_dir = Path(job["run_dir"])
    node = ray.get_runtime_context().get_node_id()
    lock = _wait_lock(Path(job["lock"]), job.get("lock_wait_s", LOCK_WAIT_S))
    domain_fd = None
    try:
        domain, domain_fd = DomainPool().acquire()
        mode, cmd = _attempt_command(job)
        before = completed_epochs(run_dir / "metrics.csv") if mode == "resume" else 0
        env = run_env(domain, job.get("extra_env"))
        env["PYTHONPATH"] = os.pathsep.join([*job["code"], *filter(None, [os.environ.get("PYTHONPATH")])])
        attempt = {"id": uuid.uuid4().hex[:12], "engine": "ray", "start": utc_now(), "mode": mode,
                   "from_epoch": before, "domain": domain, "node": node, "host": host, "command": cmd[2:]}
        rc = _run_train(job, cmd, env, attempt, pass_fds=(lock, domain_fd))
    finally:
        for fd in (lock, domain_fd):
            if fd is not None:
                os.close(fd)
    if rc < 0:
        raise RunKilled(f"the train process of {run_dir.name} was killed by signal {-rc} on {host}")
    return {"rc": rc, "node": node, "host": host, "epochs": completed_epochs(run_dir / "metrics.csv")}


def _check_shared(job: dict, host: str) -> None:
    """NotShared unless this node imports the sweep's pinned code and sees its sweep directory."""
    here = Path(__file__).resolve()
    if not any(here.is_relative_to(Path(c)) for c in job["code"]):
        raise NotShared(f"node {host} imports {here}, not the sweep's pinned code {job['code'][0]}: put the "
                        "sweep directory (its code/ worktree) on storage every node mounts at the same path")
    if not Path(job["work_dir"]).is_dir():
        raise NotShared(f"node {host} does not see the sweep directory {job['work_dir']}: it must be on "
                        "storage every node mounts at the same path")


def _attempt_command(job: dict) -> tuple[str, list[str]]:
    """("resume", its command) where the run has a checkpoint; else ("new", its command) with the
    run and bag directories removed (a retry of an attempt that died in its first epoch starts over)."""
    run_dir = Path(job["run_dir"])
    if (run_dir / "checkpoints" / "last.pt").is_file():
        return "resume", job["resume_cmd"]
    for d in (run_dir, Path(job["bag_dir"])):
        if d.exists():
            shutil.rmtree(d)
    return "new", job["new_cmd"]


def _run_train(job: dict, cmd: list[str], env: dict, attempt: dict, pass_fds: tuple[int, int]) -> int:
    """Start the train process, its output appended to the run's log, and wait for its exit code;
    the attempt's start and end go to the attempts file. Cancelled (ray.cancel raises
    KeyboardInterrupt in the wait), it stops the process at a safe point and re-raises."""
    log_path, attempts = Path(job["log"]), Path(job["attempts"])
    log_path.parent.mkdir(parents=True, exist_ok=True)
    mode, before = attempt["mode"], attempt["from_epoch"]
    with open(log_path, "ab") as log_file:
        log_file.write((f"=== {utc_now()} {mode} ({'epoch ' + str(before) + ' -> ' if mode == 'resume' else ''}"
                        f"{job['epochs']} epochs) Ray node {attempt['node'][:12]} on {attempt['host']} "
                        f"ROS_DOMAIN_ID={attempt['domain']}: {' '.join(cmd)}\n").encode())
        log_file.flush()
        t0 = time.monotonic()
        proc = subprocess.Popen(cmd, stdout=log_file, stderr=subprocess.STDOUT, env=env, start_new_session=True,
                                pass_fds=pass_fds, preexec_fn=_die_with_parent)
        _append(attempts, {**attempt, "pid": proc.pid})
        try:
            rc = proc.wait()
        except BaseException:        # ray.cancel (KeyboardInterrupt): stop at a safe point
            from ..ros.sim_processes import stop_process_groups
            rc = stop_process_groups([proc], job.get("stop_timeout", 60.0))[0]
            _append_end(attempts, attempt["id"], rc, t0)
            raise
    _append_end(attempts, attempt["id"], rc, t0)
    return rc


def _append_end(attempts: Path, attempt_id: str, rc: int, t0: float) -> None:
    """The attempt's end record: exit code and wall time since `t0` (time.monotonic)."""
    _append(attempts, {"id": attempt_id, "end": utc_now(), "exit": rc, "wall_s": round(time.monotonic() - t0, 2)})


run_task = ray.remote(num_cpus=RUN_CPUS)(execute)


# ---------------------------------------------------------------------------- the driver
@dataclass
class RayJob:
    ref: object
    started: float
    mode: str
    job: dict
    resubmitted: int = 0


def _node_lost_errors() -> tuple:
    """The errors of a task whose node went away. Ray retries most of them itself (max_retries);
    one that reaches the driver is submitted again, within the same retry budget: a worker that
    saw its raylet die fails its task with LocalRayletDiedError, which Ray does not retry."""
    names = ("LocalRayletDiedError", "NodeDiedError", "WorkerCrashedError", "RaySystemError")
    return tuple(getattr(ray.exceptions, n) for n in names if hasattr(ray.exceptions, n))


class RayRunner(Runner):
    """Runner's planning, ordering and publishing (needed, ready, command, prepare, settle);
    Ray tasks instead of local processes."""

    def __init__(self, sweep: Sweep, options: RunnerOptions, retries: int = 3) -> None:
        super().__init__(sweep, options)
        self.jobs = options.jobs or 10 ** 6    # default: every ready run submitted; Ray queues them
        self.retries = retries

    def concurrency(self) -> str:
        cpus, slots = cluster_slots()
        # the driver's own raylet: if that node dies, the driver loses every run (rerun the command)
        driver = ray.get_runtime_context().get_node_id()
        ip = next((n.get("NodeManagerAddress") for n in ray.nodes() if n.get("NodeID") == driver), "?")
        return (f"on Ray: {cpus} CPUs, {slots} runs at a time"
                + (f" (at most {self.jobs}: --jobs)" if self.jobs < 10 ** 6 else "")
                + f"; this driver on node {driver} ({ip})")

    def start(self, name: str) -> bool:
        sweep, spec = self.sweep, self.sweep.runs[name]
        run_lock = self.claim(name)
        if run_lock is None:
            return False
        try:
            mode = self.prepare(name)
        finally:
            os.close(run_lock)   # the task takes it again, on its node
        job = {"name": name, "work_dir": str(sweep.work_dir.resolve()), "code": code_paths(),
               "run_dir": str(sweep.run_dir(name).resolve()), "bag_dir": str(sweep.bag_dir(name).resolve()),
               "lock": str(sweep.lock_path(name).resolve()), "log": str(sweep.log_path(name).resolve()),
               "attempts": str(self.attempts_path(name)), "epochs": spec.planned_epochs,
               "new_cmd": self.command(spec, "new"), "resume_cmd": self.command(spec, "resume"),
               "extra_env": dict(self.opt.extra_env), "stop_timeout": self.opt.stop_timeout}
        self.attempts_path(name).parent.mkdir(parents=True, exist_ok=True)
        sweep.record(name, status="running", code_commit=sweep.code_commit)
        self.running[name] = RayJob(self.submit(job), time.monotonic(), mode, job)
        self.started_runs += 1
        done = completed_epochs(sweep.run_dir(name) / "metrics.csv") if mode == "resume" else 0
        log(f"start {name} ({'resume at epoch ' + str(done) if mode == 'resume' else 'new'}, "
            f"{spec.planned_epochs} epochs, a Ray task of {RUN_CPUS} CPUs)")
        return True

    def submit(self, job: dict):
        return run_task.options(max_retries=self.retries, retry_exceptions=[RunKilled],
                                name=f"{self.sweep.name}/{job['name']}").remote(job)

    def attempts_path(self, name: str) -> Path:
        return self.sweep.log_path(name).resolve().with_suffix(".attempts.jsonl")

    def merge_attempts(self, name: str) -> None:
        """The tasks' attempt records of the run into the manifest, each attempt id once."""
        merged: dict[str, dict] = {}
        try:
            lines = self.attempts_path(name).read_text().splitlines()
        except OSError:
            lines = []
        for line in lines:
            try:
                event = json.loads(line)
            except ValueError:
                continue       # a line cut by a node dying mid-write
            merged.setdefault(event.get("id"), {}).update(event)
        known = {a.get("id") for a in self.sweep.state.get(name, {}).get("attempts", [])}
        for key, attempt in merged.items():
            if key and key not in known:
                attempt.setdefault("end", None)
                attempt.setdefault("exit", None)
                self.sweep.add_attempt(name, attempt)

    def collect(self) -> list[str]:
        if not self.running:
            return []
        refs = {job.ref: name for name, job in self.running.items()}
        ready, _ = ray.wait(list(refs), num_returns=len(refs), timeout=0)
        names = []
        for ref in ready:
            name = refs[ref]
            job = self.running.pop(name)
            try:
                rc = ray.get(ref)["rc"]
            except ray.exceptions.TaskCancelledError:
                rc = 130
            except _node_lost_errors() as e:
                if job.resubmitted < self.retries and not self.stop_requested:
                    job.resubmitted += 1
                    log(f"{name}: its node went away ({type(e).__name__}); submitting it again "
                        f"({job.resubmitted}/{self.retries}): it resumes from its last checkpoint")
                    job.ref = self.submit(job.job)
                    self.running[name] = job
                    continue
                log(f"{name}: its Ray task failed after {self.retries} retries: {type(e).__name__}")
                rc = -1
            except ray.exceptions.RayTaskError as e:
                cause = e.cause if getattr(e, "cause", None) is not None else e
                log(f"{name}: its Ray task failed: {type(cause).__name__}: {cause}")
                rc = -1
            except ray.exceptions.RayError as e:   # worker / node died and the retries are spent
                log(f"{name}: its Ray task failed after {self.retries} retries: {type(e).__name__}: "
                    f"{str(e).strip().splitlines()[0] if str(e).strip() else ''}")
                rc = -1
            self.merge_attempts(name)
            self.settle(name, rc, time.monotonic() - job.started)
            names.append(name)
        return names

    def _stop_running(self) -> None:
        if not self.running:
            return
        log(f"stopping {len(self.running)} run(s) at a safe point ...")
        self._stopping = True
        for job in self.running.values():
            ray.cancel(job.ref, force=False)
        ray.wait([j.ref for j in self.running.values()], num_returns=len(self.running),
                 timeout=self.opt.stop_timeout + 10)
        self.collect()
