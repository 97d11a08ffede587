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


@pytest.mark.parametrize("task", list(REQUIRED))
@pytest.mark.parametrize("split", ["train", "test"])
def test_scripted_success(task, split):
    env = FetchEnv(task, goal_split=split)
    res = run_scripted_episodes(env, SEEDS, seed=1000, verbose=False)
    assert res["episodes"] == SEEDS
    assert res["success_rate"] >= REQUIRED[task], res["success_rate"]


def test_no_slide_controller():
    with pytest.raises(KeyError):
        policy_for("FetchSlide")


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
