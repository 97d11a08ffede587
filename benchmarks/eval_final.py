"""Final success of trained runs on fresh evaluation episodes (not the per-epoch evaluation's goals).

    python benchmarks/eval_final.py runs/A runs/B ... [--episodes 100] [--seed 12345] [--tasks T ...]

Each run's last checkpoint is restored (in-process simulator, nothing written) and its
deterministic policy runs `--episodes` episodes on the run's evaluation task and goal split,
with goals drawn from `--seed` (default: one no run uses for its per-epoch evaluation).
Prints one line per run and the median. ``--tasks`` evaluates each run on each of those
tasks instead (a multitask run's training tasks), one line and one median per task.
"""
from __future__ import annotations

import argparse
import statistics
import sys

from gargaml_learner.core.trainer import FRESH_EVAL_SEED as FRESH_SEED  # no per-epoch evaluation uses it


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", help="run directories (with checkpoints/last.pt)")
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--seed", type=int, default=FRESH_SEED, help="goal seed of the fresh episodes")
    p.add_argument("--tasks", nargs="+", default=None, help="evaluate on these tasks (default: the run's own)")
    args = p.parse_args(argv)
    from gargaml_learner.core import Trainer
    from gargaml_learner.envs import resume_in_process
    rates: dict[str, list[float]] = {}
    for run in args.runs:
        trainer = resume_in_process(run, progress=False, write_metrics=False)
        cfg = trainer.cfg
        for task in args.tasks or [cfg.evaluation_task]:
            rate = trainer.evaluate(task=task, episodes=args.episodes, seed=args.seed)
            rates.setdefault(task, []).append(rate)
            print(f"{run}: {cfg.algorithm} {task} epoch {trainer.epoch} env_steps {trainer.env_steps} "
                  f"success {rate:.2f} on {args.episodes} fresh {cfg.eval_goal_split}-split episodes", flush=True)
    for task, r in rates.items():
        print(f"{task}: median {statistics.median(r):.2f} over {len(r)} runs: {', '.join(f'{x:.2f}' for x in r)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
