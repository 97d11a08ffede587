"""Several tasks collected side by side (Collector.collect_tasks on a TaskGroupedEnv), ROS-free:
the point-mass grouped env plays two simulator nodes that run different tasks at once."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from gargaml_learner.core import TaskGroupedEnv, TaskRequest, Trainer, VecGoalEnv, load_config
from gargaml_learner.core.env import split_evenly
from toy_env import PointMassGroupedEnv, PointMassVecEnv, toy_goal_reward

torch.set_num_threads(1)
T = 10
TINY = ["task=PointReach", "train_tasks=[PointReach, PointSlow]", "eval_task=PointReach", f"max_episode_steps={T}",
        "episodes_per_epoch=4", "gradient_updates=4", "batch_size=32", "meta_batch_size=16", "inner_updates=2",
        "hidden_sizes=[32, 32]", "eval_episodes=2", "progress=false", "buffer_size=2000", "algorithm=gargaml"]
TASKS = ("PointReach", "PointSlow")  # observation sizes 6 and 9: the learner's obs_dim is 9


def make_trainer(env, *extra, **kw) -> Trainer:
    return Trainer(load_config("fast", [*TINY, *extra]), env, reward_fn=toy_goal_reward, **kw)


def towards_goal(obs: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """A deterministic policy (episodes then depend on the seeds only)."""
    return np.concatenate([np.clip(10 * (goal - obs[:, :3]), -1, 1), np.zeros((len(obs), 1))], 1)


def test_split_evenly():
    assert split_evenly(4, 2) == [range(0, 2), range(2, 4)]
    assert split_evenly(3, 2) == [range(0, 1), range(1, 3)]
    assert split_evenly(2, 2) == [range(0, 1), range(1, 2)]
    for bad in (0, 3):
        with pytest.raises(ValueError):
            split_evenly(2, bad)


def test_grouped_env_satisfies_both_contracts_and_the_plain_ones_only_the_first():
    env = PointMassGroupedEnv(2)
    assert isinstance(env, VecGoalEnv) and isinstance(env, TaskGroupedEnv)
    assert not isinstance(PointMassVecEnv(2), TaskGroupedEnv)
    from fetch_sim_node.sim import FetchVecEnv
    assert not hasattr(FetchVecEnv, "set_group_tasks")  # in-process: collected one task after the other
    from gargaml_learner.ros.sim_client import RosSimClient  # rclpy is imported by its constructor only
    assert all(callable(getattr(RosSimClient, m, None)) for m in ("set_group_tasks", "reset_groups", "step_groups"))
    assert hasattr(RosSimClient, "num_groups")


def test_two_tasks_collected_in_one_pass_with_the_sequential_seeds():
    env = PointMassGroupedEnv(2, envs_per_unit=2, max_episode_steps=T)  # two "nodes" of 2 instances
    seen = []
    t = make_trainer(env, on_transition=seen.append, on_episode_end=lambda e: seen.append(("end", e.task, e.phase)))
    collections = t.collector.collections
    seeds = []
    for _ in TASKS:  # the seeds two collect() calls would use
        seeds.append(t.collector.env_seed("train"))
        t.collector.collections += 1
    t.collector.collections = collections
    env.step_rounds = 0
    out = list(t.collector.collect_tasks([TaskRequest(task, 2, towards_goal) for task in TASKS], goal_split="train"))

    # one batch of 2 episodes per task, both groups stepped by the same T step calls
    assert env.step_rounds == T
    assert [e.task for e in out] == list(TASKS) and all(e.phase == "train" and len(e.success) == 2 for e in out)
    assert t.env_steps == 2 * 2 * T and t.episodes == 4 and t.collector.collections == collections + 2
    steps = [s for s in seen if isinstance(s, dict)]
    assert [s["task"] for s in steps[:4]] == ["PointReach", "PointSlow"] * 2  # interleaved: side by side
    assert [s["t"] for s in steps[:4]] == [0, 0, 1, 1]
    assert {(s["phase"], s["goal_split"]) for s in steps} == {("train", "train")}
    assert [s["episode_offset"] for s in steps[:2]] == [0, 2]
    assert [s["env_steps"] for s in steps[:2]] == [2, 4]
    assert [s for s in seen if not isinstance(s, dict)] == [("end", "PointReach", "train"),
                                                           ("end", "PointSlow", "train")]
    reach = next(s for s in steps if s["task"] == "PointReach")
    assert reach["obs"].shape == (2, 9) and not reach["obs"][:, 6:].any()  # padded to the learner's obs_dim

    # each task's episodes are those of its own env seeded as collect() would have seeded it
    for task, seed, eps in zip(TASKS, seeds, out):
        alone = make_trainer(PointMassVecEnv(2, max_episode_steps=T))
        ref = alone.collector.collect(task, "train", 2, towards_goal, seed=seed)
        np.testing.assert_array_equal(eps.goal, ref.goal)
        np.testing.assert_array_equal(eps.obs, ref.obs)
        np.testing.assert_array_equal(eps.actions, ref.actions)

    # one task after the other on the same env: 2 x T step calls (and N = 4 episodes per task)
    seq = make_trainer(env, parallel_tasks=False)
    env.step_rounds = 0
    requests = [TaskRequest(task, 2, towards_goal) for task in TASKS]
    assert [len(e.success) for e in seq.collector.collect_tasks(requests, goal_split="train")] == [4, 4]
    assert env.step_rounds == 2 * T


def test_uneven_requests_and_idle_groups():
    """A task needing more batches than the other runs on alone; the finished group is not stepped."""
    env = PointMassGroupedEnv(2, max_episode_steps=T)
    t = make_trainer(env)
    env.step_rounds = 0
    requests = [TaskRequest("PointReach", 3, towards_goal), TaskRequest("PointSlow", 1, towards_goal)]
    out = list(t.collector.collect_tasks(requests, goal_split="train"))
    assert [len(e.success) for e in out] == [3, 1]
    assert env.step_rounds == 3 * T and t.env_steps == 4 * T


def test_fewer_groups_than_tasks_falls_back_to_one_task_after_the_other():
    env = PointMassGroupedEnv(1, envs_per_unit=2, max_episode_steps=T)
    t = make_trainer(env)
    assert not t.collector.collects_in_parallel(2)
    env.step_rounds = 0
    out = list(t.collector.collect_tasks([TaskRequest(task, 2, towards_goal) for task in TASKS], goal_split="train"))
    assert [e.task for e in out] == list(TASKS) and env.step_rounds == 2 * T  # one batch of 2 per task, in turn
    assert make_trainer(PointMassGroupedEnv(2, max_episode_steps=T)).collector.collects_in_parallel(2)
    sequential = make_trainer(PointMassGroupedEnv(2, max_episode_steps=T), parallel_tasks=False)
    assert not sequential.collector.collects_in_parallel(2)


def buffer_tasks(buffer) -> set[str]:
    return {buffer.task_names[i] for i in buffer.task[:buffer.size]}


def gargaml_epoch(parallel: bool):
    env = PointMassGroupedEnv(2, max_episode_steps=T)
    phases = []
    t = make_trainer(env, "epochs=1", "cycles=2", parallel_tasks=parallel,
                     on_transition=lambda b: phases.append((b["phase"], b["task"])))
    env.step_rounds = 0
    row = t.train_epoch()
    return t, env, row, phases


def test_gargaml_collects_each_cycle_in_parallel_into_the_right_buffers():
    t, env, row, phases = gargaml_epoch(parallel=True)
    s, seq_env, _, seq_phases = gargaml_epoch(parallel=False)
    for task in TASKS:  # R_i and R_meta_i each hold only their own task's episodes
        assert buffer_tasks(t.algo.buffer_for(task)) == {task}
        assert buffer_tasks(t.algo.meta_buffer_for(task)) == {task}
        assert len(t.algo.buffer_for(task)) == len(s.algo.buffer_for(task)) == 2 * 2  # cycles x episodes
        assert len(t.algo.meta_buffer_for(task)) == len(s.algo.meta_buffer_for(task)) == 2 * 2
    # with 1 instance per group and the episode counts multiples of N, the same counts and step
    # calls as one task after the other: the cycle's tasks side by side instead of in turn
    assert (t.env_steps, t.episodes, t.collector.collections) == (s.env_steps, s.episodes, s.collector.collections)
    assert env.step_rounds == seq_env.step_rounds == 2 * (2 + 2) * T + T  # + evaluation (flat)
    kinds = {("train", "PointReach"), ("train", "PointSlow"), ("meta", "PointReach"), ("meta", "PointSlow")}
    assert set(phases) == set(seq_phases) == kinds | {("eval", "PointReach")}
    # in parallel the tasks alternate step by step; in turn, each task's T steps come in a run
    assert phases[:2] == [("train", "PointReach"), ("train", "PointSlow")]
    assert seq_phases[:2] == [("train", "PointReach")] * 2
    assert np.isfinite(row["post_adapt_success"])


def test_parallel_collection_is_deterministic():
    rows = [gargaml_epoch(parallel=True)[2] for _ in range(2)]
    for row in rows:
        row.pop("wall_time_s")
    assert rows[0] == rows[1]
