"""Scripted controllers (sim/scripted.py) and the `gargaml demo` subcommand."""
from __future__ import annotations

import io
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
try:
    import fetch_sim_node.sim  # noqa: F401
except ImportError:  # checkout without the colcon overlay
    sys.path.insert(0, str(ROOT / "src" / "fetch_sim_node"))

from fetch_sim_node.demo import register, run_scripted_episodes  # noqa: E402
from fetch_sim_node.sim import FetchEnv  # noqa: E402
from fetch_sim_node.sim.scripted import policy_for  # noqa: E402

SEEDS = 40
# required success rate at the last step, over SEEDS seeded episodes
REQUIRED = {"FetchReach": 0.95, "FetchPush": 0.90, "FetchPickAndPlace": 0.85}
# Slide: one open-loop two-step strike, aimed from a measured speed-to-distance table (0.60 train
# / 0.58 test on 100 seeds, 0.675 / 0.60 on these 40). The floor is far above a random policy's
# (0 of 40) and above the one-step strike's 0.28 on test (zone D: most goals are beyond its reach).
REQUIRED_SLIDE = {"train": 0.45, "test": 0.40}


@pytest.mark.parametrize("task", list(REQUIRED))
@pytest.mark.parametrize("split", ["train", "test"])
def test_scripted_success(task, split):
    env = FetchEnv(task, goal_split=split)
    res = run_scripted_episodes(env, SEEDS, seed=1000, verbose=False)
    assert res["episodes"] == SEEDS
    assert res["success_rate"] >= REQUIRED[task], res["success_rate"]


@pytest.mark.parametrize("split", ["train", "test"])
def test_scripted_slide_success(split):
    env = FetchEnv("FetchSlide", goal_split=split)
    res = run_scripted_episodes(env, SEEDS, seed=1000, verbose=False)
    assert res["success_rate"] >= REQUIRED_SLIDE[split], res["success_rate"]


def test_slide_strike_scales_with_distance():
    """Puck at rest, gripper behind it and low: the strike speed grows with the distance to
    the goal and points at the goal; a sliding puck gets no push."""
    obs = {"observation": np.zeros(25), "desired_goal": np.array([1.5, 0.8, 0.42])}
    obs["observation"][3:6] = [1.2, 0.8, 0.42]                   # puck
    obs["observation"][:3] = [1.15, 0.8, 0.415]                  # gripper 5 cm behind, push height
    policy = policy_for("FetchSlide")
    near = policy({**obs, "desired_goal": np.array([1.3, 0.8, 0.42])})
    far = policy(obs)
    assert 0 < near[0] < far[0] <= 1.0 and abs(far[1]) < 1e-9
    sliding = {**obs, "observation": obs["observation"].copy()}
    sliding["observation"][14] = 0.02                            # puck moving away at 0.5 m/s
    action = policy(sliding)
    np.testing.assert_allclose(action[:2], 0.0)
    assert action[2] > 0


def test_slide_strike_second_step_keeps_pushing():
    """The strike's second step: the puck has started sliding with the gripper still on it, so the
    gripper goes on along the puck-to-goal line at the strike's speed (one step slides the puck
    only 0.40 m at full speed); once the gripper has fallen behind, it keeps off."""
    obs = {"observation": np.zeros(25), "desired_goal": np.array([1.8, 0.8, 0.42])}
    obs["observation"][3:6] = [1.2, 0.8, 0.42]                   # puck, 0.6 m from the goal
    obs["observation"][:3] = [1.17, 0.8, 0.415]                  # gripper 3 cm behind, in contact
    obs["observation"][14] = 0.02                                # puck sliding away
    policy = policy_for("FetchSlide")
    action = policy(obs)
    assert action[0] > 0.85 and abs(action[1]) < 1e-9 and action[2] == 0.0
    behind = {**obs, "observation": obs["observation"].copy()}
    behind["observation"][0] = 1.12                              # 8 cm behind: the puck has left it
    np.testing.assert_allclose(policy(behind)[:2], 0.0)


def test_unknown_task_has_no_controller():
    with pytest.raises(KeyError, match="available"):
        policy_for("FetchFly")


def test_demo_subcommand():
    import argparse

    parser = argparse.ArgumentParser()
    register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["demo", "--task", "FetchReach", "--episodes", "2", "--seed", "3",
                              "--goal-split", "test"])
    assert (args.task, args.episodes, args.seed, args.goal_split) == ("FetchReach", 2, 3, "test")
    out = io.StringIO()
    env = FetchEnv(args.task, goal_split=args.goal_split)
    res = run_scripted_episodes(env, args.episodes, seed=args.seed, out=out)
    text = out.getvalue()
    assert text.count("episode ") == 2 and "2/2 episodes succeeded" in text
    assert res["successes"] == 2
    assert np.isclose(res["success_rate"], 1.0)
    import contextlib

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert args.func(args) == 0
    assert "FetchReach: 2/2 episodes succeeded" in buf.getvalue()
