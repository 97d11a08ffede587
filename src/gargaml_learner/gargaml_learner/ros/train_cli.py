"""`gargaml train` / `ros2 run gargaml_learner train`: train against simulator nodes over ROS.

By default the simulator node(s) are started as child processes and stopped
on exit (Ctrl-C included); `--attach NS...` uses nodes already running (another
terminal, another host). Tasks are switched through the simulators' set_task
service. Every transition goes to the run's bag (`bags/<run>/`), one MCAP file
per epoch; `--resume RUN_DIR` continues an interrupted run exactly, and
`--from-bag DIR...` trains offline from recorded experience.
"""
from __future__ import annotations

import argparse
import sys
from contextlib import ExitStack

from .train_plan import TrainError, resolve_plan


def namespace_arg(text: str) -> str:
    """argparse type of --namespace: the absolute namespace, or one `error:` line (exit 2)."""
    from fetch_sim_node.interface import check_namespace
    try:
        return check_namespace(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def register(subparsers: argparse._SubParsersAction) -> None:
    from ..core.config import ALGORITHMS, available_presets
    from fetch_sim_node.interface import LEARNER_NAMESPACE
    from fetch_sim_node.sim import GOAL_SPLITS, TASKS

    p = subparsers.add_parser(
        "train", help="train sac_her / mtl / gargaml against the simulator over ROS",
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    g = p.add_argument_group("what to train")
    g.add_argument("--algo", choices=ALGORITHMS, help="algorithm (default: the preset's)")
    g.add_argument("--preset", default="fast",
                   help=f"hyper-parameter preset, one of {', '.join(available_presets())} or a YAML path "
                        "(default: fast)")
    g.add_argument("--task", choices=TASKS, metavar="TASK",
                   help=f"train and evaluate on this one task, any algorithm (mtl / gargaml: single-task); "
                        f"one of {', '.join(TASKS)}")
    g.add_argument("--tasks", nargs="+", choices=TASKS, metavar="TASK",
                   help="the training tasks of mtl / gargaml (evaluated on --eval-task, else the preset's eval_task, "
                        "else the first)")
    g.add_argument("--train-split", choices=GOAL_SPLITS, help="goal zone of training episodes")
    g.add_argument("--eval-task", choices=TASKS, metavar="TASK",
                   help="held-out evaluation task (default: the (first) training task)")
    g.add_argument("--eval-split", choices=GOAL_SPLITS, help="goal zone of evaluation episodes")
    g.add_argument("--epochs", type=int)
    g.add_argument("--seed", type=int)
    g.add_argument("--num-envs", type=int, help="environment instances stepped in lockstep")
    g.add_argument("--init", metavar="CKPT", help="fine-tune: start from this checkpoint's networks")
    g.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override any config value (repeatable), e.g. --set tau=0.05")
    r = p.add_argument_group("run, resume and bags")
    r.add_argument("--run-dir", help="where config, metrics and checkpoints go (default: runs/<run>)")
    r.add_argument("--resume", metavar="RUN_DIR", help="continue the interrupted run in RUN_DIR exactly")
    r.add_argument("--bag-dir", help="the run's bag directory (default: bags/<run>)")
    r.add_argument("--no-bag", action="store_true", help="do not record the run's experience")
    r.add_argument("--from-bag", nargs="+", metavar="BAG", help="train offline from these bags (no simulator)")
    r.add_argument("--offline-updates", type=int,
                   help="gradient updates per task per epoch with --from-bag (default: cycles * gradient_updates)")
    r.add_argument("--eval-sim", action="store_true",
                   help="with --from-bag: evaluate each epoch on a simulator (started or attached)")
    s = p.add_argument_group("simulators")
    s.add_argument("--attach", nargs="+", metavar="NS",
                   help="use simulator nodes already running under these namespaces")
    s.add_argument("--num-sims", type=int, help="simulator processes to start (default 1)")
    s.add_argument("--sim-namespace",
                   help="namespace of the started simulator (several: NS0, NS1, ...; default: one unique "
                        "to the run, /fetch_sim_<pid>_<random>; with --resume the run's own)")
    s.add_argument("--in-process", action="store_true",
                   help="no ROS: step the simulator in this process (comparisons, benchmarks)")
    s.add_argument("--sim-timeout", type=float, default=30.0, help="seconds to wait for simulator replies")
    p.add_argument("--namespace", type=namespace_arg, metavar="NS",
                   help=f"namespace of this learner's live topics NS/episode and NS/status (default: "
                        f"{LEARNER_NAMESPACE}; give two runs in one ROS domain different ones)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (one line per epoch)")
    p.add_argument("--no-tensorboard", action="store_true",
                   help="no TensorBoard events (default: per-epoch scalars next to metrics.csv, "
                        "for `tensorboard --logdir runs/`)")
    p.set_defaults(func=run)



# ---------------------------------------------------------------------------- the command
def run(args: argparse.Namespace) -> int:
    """`gargaml train`: exit 0 done, 1 simulator failure / busy simulator / I/O error, 2 user error,
    130 interrupted."""
    from ..console import keep_going_without_stdout
    from .sim_client import SimulatorError, SimulatorTimeout
    keep_going_without_stdout()  # `train | head -1`: the output stops, not the training
    try:
        return _run(args)
    except TrainError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except (SimulatorTimeout, SimulatorError) as e:  # before training started (connect, set_task)
        print(f"error: {e}", file=sys.stderr)
        return 1
    except OSError as e:  # e.g. the disk filled up or went read-only mid-run
        where = f" {e.filename}" if e.filename else ""
        print(f"error: cannot write{where}: {e.strerror or e}", file=sys.stderr)
        return 1


MAX_SIM_RESTARTS = 3  # simulator failures a run heals from (restart or re-attach, then resume)


def _run(args: argparse.Namespace) -> int:
    """Plan once (under the run's directory locks, kept until the process ends), then train."""
    with ExitStack() as locks:  # the run and bag directory locks, held through every restart
        plan = resolve_plan(args, locks)  # every check; nothing but the locked directories written
        return _train_with_restarts(args, plan)


def _train_with_restarts(args: argparse.Namespace, plan) -> int:
    """Train; when a simulator dies or stops answering after the first checkpoint, start it
    again (or wait for an attached one) and continue from that checkpoint."""
    from fetch_sim_node.sim import SimError
    from .sim_client import SimulatorBusy, SimulatorError, SimulatorTimeout
    from .sim_processes import SimulatorExited
    from .train_plan import resume_plan
    from .train_session import resume_hint

    failures = 0
    while True:
        try:
            return _train(plan)
        except SimulatorBusy as e:
            # another learner owns the simulator (one learner per simulator): not healed by a
            # restart; exit 1, not 2: the command is right, the simulator is taken for now
            print(f"error: {e}", file=sys.stderr)
            return 1
        except (SimulatorTimeout, SimulatorExited) as e:
            failures += 1
            checkpoint = (plan.run_dir / "checkpoints" / "last.pt").is_file()
            if failures > MAX_SIM_RESTARTS or not checkpoint or not plan.use_ros:
                why = "" if checkpoint else " before the first checkpoint"
                print(f"\n[train] stopped: simulator failure{why}: {e}\n[train] {resume_hint(plan, checkpoint)}",
                      file=sys.stderr)
                return 1
            what = "waiting for the attached simulators" if plan.attach else "restarting the simulators"
            print(f"\n[train] simulator failure: {e}\n[train] {what} and resuming from the last checkpoint "
                  f"(recovery {failures}/{MAX_SIM_RESTARTS})", file=sys.stderr, flush=True)
            plan = resume_plan(args, plan)
        except (SimulatorError, SimError) as e:  # the simulator refused what the learner sent: not healed
            print(f"\n[train] stopped: simulator failure: {e}\n[train] {resume_hint(plan, True)}", file=sys.stderr)
            return 1
        except OSError as e:  # a full disk: the last checkpoint and bag split are intact, no .tmp left
            checkpoint = (plan.run_dir / "checkpoints" / "last.pt").is_file()
            print(f"\nerror: cannot write {e.filename or ''}: {e.strerror or e}\n[train] once there is space: "
                  f"{resume_hint(plan, checkpoint)}", file=sys.stderr)
            return 1


def _train(plan) -> int:
    """One attempt: the parts in the order they are used, all stopped when it ends."""
    from ..core import CheckpointError, ConfigError
    from ..core.progress import ProgressReporter
    from .train_session import (build_trainer, fill_from_bags, open_env, open_recorder, stop_on_signals,
                                train_loop)

    with ExitStack() as stack:
        stop = stop_on_signals(stack)
        env, plan = open_env(stack, plan, stop)
        recorder = open_recorder(stack, plan, env)
        progress = ProgressReporter(plan.cfg, enabled=plan.cfg.progress)
        stack.callback(progress.close)
        try:
            trainer = build_trainer(stack, plan, env, recorder, progress, stop)
        except (CheckpointError, ConfigError, ValueError) as e:
            raise TrainError(str(e)) from None
        fill_from_bags(plan, trainer)
        return train_loop(plan, trainer, recorder)
