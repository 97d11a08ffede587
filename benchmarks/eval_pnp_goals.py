"""FetchPickAndPlace runs: success on table goals and on in-air goals apart, and how often the block is lifted.

    python benchmarks/eval_pnp_goals.py runs/A runs/B ... [--episodes 200] [--seed 271828]

Each run's last checkpoint is restored (in-process simulator, nothing written) and its
deterministic policy runs ``--episodes`` fresh episodes on the run's evaluation task and goal
split (goals from ``--seed``, as ``eval_final.py``). Half of the reference PickAndPlace goals
are lifted by U(0, 0.45) m above the table; a goal more than 5 mm above the block's resting
height counts as in the air, and an episode lifts the block when the block rises more than
2.5 cm above that height at some step.
"""
from __future__ import annotations

import argparse
import sys

from eval_final import FRESH_SEED  # no run's per-epoch evaluation uses it

AIR_MARGIN = 0.005    # m above the block's resting height
LIFT_MARGIN = 0.025   # m: the block is off the table (half its size)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", help="run directories (with checkpoints/last.pt)")
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--seed", type=int, default=FRESH_SEED, help="goal seed of the fresh episodes")
    args = p.parse_args(argv)
    from gargaml_learner.core import Trainer
    from gargaml_learner.envs import resume_in_process
    for run in args.runs:
        trainer = resume_in_process(run, progress=False, write_metrics=False)
        task = trainer.cfg.evaluation_task
        if task != "FetchPickAndPlace":
            print(f"{run}: evaluates {task}, not FetchPickAndPlace", file=sys.stderr)
            return 2
        eps = trainer.collector.collect(task, trainer.cfg.eval_goal_split, args.episodes,
                              trainer.algo.policy(None, deterministic=True), phase="eval", seed=args.seed)
        rest = eps.ag[:, 0, 2].min()  # the block's height at reset, on the table
        air = eps.goal[:, 2] > rest + AIR_MARGIN
        lifted = eps.ag[:, :, 2].max(1) > rest + LIFT_MARGIN
        print(f"{run}: epoch {trainer.epoch}, {len(air)} episodes: success {eps.success.mean():.2f}; "
              f"table goals {eps.success[~air].mean():.2f} (n={int((~air).sum())}), "
              f"air goals {eps.success[air].mean():.2f} (n={int(air.sum())}); "
              f"block lifted in {lifted.mean():.2f} of the episodes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
