"""Learning and end-to-end runs against the real in-process simulator (fetch_sim_node.sim)."""
from __future__ import annotations

import csv
import time

import pytest
import torch

from gargaml_learner.core import Trainer, load_config
from gargaml_learner.envs import make_env

sim = pytest.importorskip("fetch_sim_node.sim")
torch.set_num_threads(1)

TINY = ["epochs=1", "cycles=1", "episodes_per_epoch=2", "num_envs=2", "gradient_updates=3", "batch_size=32",
        "meta_batch_size=16", "inner_updates=2", "hidden_sizes=[32, 32]", "eval_episodes=2", "progress=false",
        "buffer_size=5000", "max_episode_steps=10"]


@pytest.mark.slow
def test_sac_her_fast_preset_learns_fetch_reach_test_zone(tmp_path):
    cfg = load_config("fast", ["progress=false"])
    assert cfg.task == "FetchReach" and cfg.eval_goal_split == "test" and cfg.train_goal_split == "train"
    t0 = time.perf_counter()
    trainer = Trainer(cfg, make_env(cfg), run_dir=tmp_path / "reach")
    rows = trainer.train()
    elapsed = time.perf_counter() - t0
    final = trainer.evaluate(episodes=40)  # 40 fresh test-zone goals (deterministic policy)
    print(f"FetchReach fast: {elapsed:.0f}s, {trainer.env_steps} env steps, test success per epoch "
          f"{[r['test_success'] for r in rows]}, final {final:.2f}")
    assert final >= 0.9
    assert rows[-1]["test_success"] >= 0.9
    assert elapsed < 300


@pytest.mark.parametrize("algorithm", ["mtl", "gargaml"])
def test_multitask_algorithms_run_end_to_end_and_fine_tune(tmp_path, algorithm):
    extra = ["second_order=true"] if algorithm == "gargaml" else []
    cfg = load_config(f"paper_{algorithm}", [*TINY, "train_tasks=[FetchReach, FetchPush]", "eval_task=FetchSlide",
                                             "epochs=2", *extra])
    trainer = Trainer(cfg, make_env(cfg), run_dir=tmp_path / algorithm)
    assert trainer.obs_dim == 25  # Reach's 10-dim observations are zero-padded to Push's 25
    rows = trainer.train()
    assert [r["epoch"] for r in rows] == [1, 2]
    # each epoch collects its planned env steps, evaluates on the held-out task, and updates
    assert [r["env_steps"] for r in rows] == [cfg.env_steps_per_epoch, 2 * cfg.env_steps_per_epoch]
    assert all(0.0 <= r["test_success"] <= 1.0 and r["critic_loss"] > 0 for r in rows)
    assert rows[1]["grad_updates"] > rows[0]["grad_updates"] > 0
    if algorithm == "gargaml":  # every train task each epoch, each with its post-adaptation episodes
        assert all(r["task"] == "FetchReach+FetchPush" for r in rows)
        for task in ("FetchReach", "FetchPush"):
            assert trainer.algo.buffer_for(task).size > 0 and trainer.algo.meta_buffer_for(task).size > 0
        assert all(r["meta_loss"] > 0 and r["meta_grad_norm"] > 0 for r in rows)
    else:  # one drawn train task per epoch, all into the one shared buffer
        assert {r["task"] for r in rows} <= {"FetchReach", "FetchPush"}
        assert set(trainer.algo.buffers["main"].task_names) == {r["task"] for r in rows}
    # fine-tune SAC+HER on the held-out task from this initialisation
    ckpt = tmp_path / algorithm / "checkpoints" / "last.pt"
    ft_cfg = load_config("paper_sac_her", [*TINY, "task=FetchSlide", "eval_goal_split=all",
                                           f"init_checkpoint={ckpt}"])
    ft = Trainer(ft_cfg, make_env(ft_cfg), run_dir=tmp_path / "ft")
    assert torch.equal(ft.algo.sac.actor.body[0].weight, trainer.algo.sac.actor.body[0].weight)
    ft.train()
    with open(tmp_path / "ft" / "metrics.csv") as f:
        assert len(list(csv.DictReader(f))) == 1


@pytest.mark.slow
def test_gargaml_budget_learns_fetch_reach_test_zone(tmp_path):
    """Experiment 1 protocol (train zones A-C, test zone D) with GARGAML's budget schedule:
    critic-only meta-updates must learn Reach, not only run (the paper's one meta-step per
    cycle did not learn it in 20 epochs)."""
    cfg = load_config("budget", ["progress=false", "seed=1"], algorithm="gargaml", train_tasks=["FetchReach"],
                      eval_task="FetchReach")
    assert cfg.meta_iterations_per_cycle > 1 and cfg.train_goal_split == "train" and cfg.eval_goal_split == "test"
    trainer = Trainer(cfg, make_env(cfg), run_dir=tmp_path / "gargaml")
    rows = trainer.train()
    final = trainer.evaluate(episodes=40)
    print(f"GARGAML FetchReach: test success per epoch {[r['test_success'] for r in rows]}, final {final:.2f}")
    assert final >= 0.8
    assert trainer.algo.meta_buffer_for("FetchReach").size > 0


@pytest.mark.slow
def test_mtl_learns_fetch_reach_while_sharing_its_buffer_with_push(tmp_path):
    """MTL (one buffer, a task per epoch) on Reach + Push: the Reach part is learnt."""
    cfg = load_config("fast", ["algorithm=mtl", "train_tasks=[FetchReach, FetchPush]", "eval_task=FetchReach",
                               "epochs=16", "progress=false", "seed=1"])
    trainer = Trainer(cfg, make_env(cfg), run_dir=tmp_path / "mtl")
    rows = trainer.train()
    tasks = [r["task"] for r in rows]
    assert {"FetchReach", "FetchPush"} <= set(tasks)
    final = trainer.evaluate(episodes=40)
    print(f"MTL: tasks {tasks}, Reach test success per epoch {[r['test_success'] for r in rows]}, final {final:.2f}")
    assert final >= 0.8


def random_play_success(task: str, goal_split: str, episodes: int = 40, seed: int = 7) -> float:
    """Success at the last step of uniform random actions (the floor a learner must beat)."""
    import numpy as np
    env = sim.FetchVecEnv(4, task=task, goal_split=goal_split, seed=seed)
    rng = np.random.default_rng(seed)
    successes = []
    for _ in range(episodes // 4):
        env.reset()
        for _ in range(env.max_episode_steps):
            _, _, s = env.step(rng.uniform(-1, 1, (4, 4)))
        successes.extend(np.asarray(s, bool).tolist())
    return float(np.mean(successes))


@pytest.mark.slow
def test_sac_her_budget_learns_fetch_push_beyond_random_play(tmp_path):
    """A few minutes of the budget Push schedule (20 epochs, 40k env steps) push the block onto
    test-zone goals, which random play does not. One of the 4 training episodes a cycle is the
    scripted controller's (``scripted_envs=1``, as the PickAndPlace preset): without them, where
    learning starts varies from epoch ~17 to ~45 over seeds and machines (seed 1 in float32 on
    an AVX2 CPU: 0.03 at epoch 30). Batches of 256 in float32 on every CPU, so the test costs
    the same everywhere (~4 min on 2 AVX2 cores). The train success counts the learnt policy's
    episodes only, and the final figure is its deterministic policy on held-out zone D."""
    cfg = load_config("budget", ["progress=false", "seed=1", "epochs=20", "scripted_envs=1", "batch_size=256",
                                 "precision=float32", "sac_update=compiled"],
                      algorithm="sac_her", task="FetchPush")
    random_success = random_play_success("FetchPush", cfg.eval_goal_split)
    trainer = Trainer(cfg, make_env(cfg), run_dir=tmp_path / "push")
    rows = trainer.train()
    final = trainer.evaluate(episodes=40)
    late_train = sum(r["train_success"] for r in rows[-5:]) / 5
    print(f"FetchPush budget: random play {random_success:.2f}; train success of the last 5 epochs "
          f"{late_train:.3f}; test per epoch {[r['test_success'] for r in rows]}; final {final:.2f}")
    assert random_success <= 0.05
    assert late_train >= 0.15 and final >= 0.25
