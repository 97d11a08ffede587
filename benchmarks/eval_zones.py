"""Where a trained object-task policy succeeds and how it fails, per goal zone.

    python benchmarks/eval_zones.py runs/A [runs/B ...] [--train-episodes 300] [--test-episodes 100] [--scripted]

Each run's last checkpoint is restored (in-process simulator, nothing written). Its deterministic
policy runs fresh episodes on the train split (zones A, B, C) and on the test split (zone D),
goals from ``eval_final.FRESH_SEED``. Per zone it prints the success rate and the mean distance
from the object's start to the goal. For the failures it prints the median final error, and the
fraction where the object went further than the goal was ("overshoot") or moved less than 2 cm
("untouched"). ``--scripted`` also runs the task's scripted controller (``sim/scripted.py``)
on the same episodes, a policy with no learnt bias between zones. Written to tell a held-out-zone
gap (zone D against its mirror zone A) from a reach or strength limit (undershoot on far goals)
on FetchSlide.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from eval_final import FRESH_SEED  # noqa: E402

UNTOUCHED_M = 0.02  # the object moved less than this: the policy never struck it


def zone_breakdown(goal: np.ndarray, ag_start: np.ndarray, ag_end: np.ndarray, success: np.ndarray,
                   centre: np.ndarray) -> list[dict]:
    """One row per zone present, in zone order.

    goal, ag_start, ag_end: [N, 3] desired goal, object at the first and at the last step;
    success: [N] 0/1; centre: [2] the zones' x-y centre O."""
    from fetch_sim_node.sim.zones import ZONES, zone_of
    zones = zone_of(goal[:, :2], centre)
    to_goal = np.linalg.norm(goal[:, :2] - ag_start[:, :2], axis=1)
    travelled = np.linalg.norm(ag_end[:, :2] - ag_start[:, :2], axis=1)
    error = np.linalg.norm(ag_end - goal, axis=1)
    rows = []
    for z in ZONES:
        m = zones == z
        if not m.any():
            continue
        fail = m & (success < 0.5)
        rows.append({
            "zone": z, "episodes": int(m.sum()), "success": float(success[m].mean()),
            "goal_distance": float(to_goal[m].mean()), "failures": int(fail.sum()),
            "failure_error": float(np.median(error[fail])) if fail.any() else float("nan"),
            "overshoot": float(np.mean(travelled[fail] > to_goal[fail])) if fail.any() else float("nan"),
            "untouched": float(np.mean(travelled[fail] < UNTOUCHED_M)) if fail.any() else float("nan"),
        })
    return rows


def format_row(run: str, split: str, r: dict) -> str:
    return (f"{run} {split:5s} zone {r['zone']}: success {r['success']:.2f} of {r['episodes']}, "
            f"object-to-goal {r['goal_distance']:.2f} m | {r['failures']} failures: median error "
            f"{r['failure_error']:.3f} m, overshoot {r['overshoot']:.2f}, untouched {r['untouched']:.2f}")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", help="run directories (with checkpoints/last.pt) of an object task")
    p.add_argument("--train-episodes", type=int, default=300)
    p.add_argument("--test-episodes", type=int, default=100)
    p.add_argument("--seed", type=int, default=FRESH_SEED, help="goal seed of the fresh episodes")
    p.add_argument("--scripted", action="store_true", help="also the scripted controller, on the first run's simulator")
    args = p.parse_args(argv)
    from fetch_sim_node.sim.scripted import batch_policy_for
    from fetch_sim_node.sim.tasks import Task
    from gargaml_learner.core import Trainer
    from gargaml_learner.envs import resume_in_process
    for run in args.runs:
        trainer = resume_in_process(run, progress=False, write_metrics=False)
        task = trainer.cfg.evaluation_task
        if task == "FetchReach":
            p.error(f"{run}: FetchReach has no object to break down")
        centre = Task(task).goal_centre
        print(f"{run}: {trainer.cfg.algorithm} {task} epoch {trainer.epoch} env_steps {trainer.env_steps}")
        policies = [(run, trainer.algo.policy(None, deterministic=True))]
        if args.scripted and run == args.runs[0]:
            policies.append(("scripted", batch_policy_for(task)))
        for name, policy in policies:
            for split, n in (("train", args.train_episodes), ("test", args.test_episodes)):
                eps = trainer.collector.collect(task, split, n, policy, phase="eval", seed=args.seed)
                for row in zone_breakdown(eps.goal, eps.ag[:, 0], eps.ag[:, -1], eps.success, centre):
                    print(format_row(name, split, row), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
