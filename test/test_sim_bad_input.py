"""Bad input never corrupts the simulator (property-based, hypothesis)."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

ROOT = Path(__file__).resolve().parents[1]
try:
    import fetch_sim_node.sim  # noqa: F401
except ImportError:  # checkout without the colcon overlay
    sys.path.insert(0, str(ROOT / "src" / "fetch_sim_node"))

from fetch_sim_node.sim import SPECS, FetchEnv, FetchVecEnv, GoalOutOfWorkspaceError, InvalidActionError  # noqa: E402

SETTINGS = settings(max_examples=120, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])

floats = st.floats(allow_nan=True, allow_infinity=True, width=64)
big_floats = st.floats(min_value=-1e300, max_value=1e300, allow_nan=False, allow_infinity=False)
shapes = st.sampled_from([(4,), (3,), (5,), (0,), (1, 4), (4, 1), (2, 4), ()])
arrays = hnp.arrays(np.float64, shapes, elements=floats)
junk = st.one_of(arrays, st.none(), st.text(max_size=4), st.lists(floats, max_size=6),
                 st.lists(st.text(max_size=2), min_size=4, max_size=4),
                 hnp.arrays(np.float32, (4,), elements=st.floats(width=32)),
                 st.just(np.array([1, 2, 3, 4], dtype=object)), st.just({"a": 1}),
                 st.just(np.array([0.1, 0.2, 0.3, 0.4]) * 1j), st.just(["1", "2", "3", "4"]),
                 hnp.arrays(np.int64, (4,), elements=st.integers(-10**12, 10**12)))


def _same_state(s1, s2):
    assert s1["episode_step"] == s2["episode_step"]
    np.testing.assert_array_equal(s1["physics"], s2["physics"])
    np.testing.assert_array_equal(s1["goal"], s2["goal"])
    np.testing.assert_array_equal(s1["obs"], s2["obs"])


def _is_valid(a) -> bool:
    try:
        if np.asarray(a).dtype.kind not in "biufO":
            return False
        arr = np.array(a, dtype=np.float64)
    except (TypeError, ValueError):
        return False
    return arr.shape == (4,) and bool(np.isfinite(arr).all())


@pytest.fixture(scope="module")
def envs():
    return FetchEnv("FetchPickAndPlace", seed=0), FetchEnv("FetchPickAndPlace", seed=0)


@SETTINGS
@given(action=junk, warm=st.integers(0, 3))
def test_rejected_actions_leave_state_untouched(envs, action, warm):
    env, twin = envs  # twin: the same episode, never sent the bad action
    for e in envs:
        e.reset(seed=1)
        for _ in range(warm):
            e.step([0.3, -0.2, 0.1, 0.5])
    before = env.get_state()
    if _is_valid(action):
        env.step(action)
        return
    with pytest.raises(InvalidActionError):
        env.step(action)
    _same_state(before, env.get_state())
    # and the env goes on as if the bad action had never come: the twin's next step, exactly
    obs, r, s = env.step([0.2, 0.1, -0.3, 0.4])
    obs_twin, r_twin, s_twin = twin.step([0.2, 0.1, -0.3, 0.4])
    assert (r, s) == (r_twin, s_twin)
    for key in obs_twin:
        np.testing.assert_array_equal(obs[key], obs_twin[key])
    _same_state(twin.get_state(), env.get_state())


@SETTINGS
@given(action=hnp.arrays(np.float64, (4,), elements=big_floats))
def test_huge_actions_equal_clipped(envs, action):
    a_env, b_env = envs
    oa = a_env.reset(seed=2)
    ob = b_env.reset(seed=2)
    for _ in range(2):
        oa, ra, sa = a_env.step(action)
        ob, rb, sb = b_env.step(np.clip(action, -1.0, 1.0))
    for k in oa:
        np.testing.assert_array_equal(oa[k], ob[k])
    assert (ra, sa) == (rb, sb)
    assert np.all(np.isfinite(oa["observation"]))


@SETTINGS
@given(goal=hnp.arrays(np.float64, st.sampled_from([(3,), (2,), (4,), (1, 3)]), elements=floats))
def test_bad_goals_rejected(envs, goal):
    env, _ = envs
    env.reset(seed=3)
    before = env.get_state()
    lo, hi = np.array(SPECS[env.task].workspace).T
    ok = goal.shape == (3,) and np.isfinite(goal).all() and np.all(goal >= lo) and np.all(goal <= hi)
    if ok:
        env.set_goal(goal)
        return
    with pytest.raises(GoalOutOfWorkspaceError):
        env.set_goal(goal)
    _same_state(before, env.get_state())


@settings(max_examples=40, deadline=None, derandomize=True)
@given(actions=hnp.arrays(np.float64, st.sampled_from([(2, 4), (3, 4), (2, 3), (4,), (2, 4, 1)]),
                          elements=floats))
def test_vec_env_rejects_whole_batch(actions):
    venv = FetchVecEnv(2, task="FetchPush", seed=0)
    venv.reset()
    before = [e.get_state() for e in venv.envs]
    if actions.shape == (2, 4) and np.isfinite(actions).all():
        venv.step(actions)
        return
    with pytest.raises(InvalidActionError):
        venv.step(actions)
    for e, b in zip(venv.envs, before):
        _same_state(b, e.get_state())


# ---------------------------------------------------------------------------- `gargaml sim` arguments (issue 22, item 6)
def _sim_args(**kw):
    import argparse
    base = dict(num_envs=1, seed=-1, namespace="/fetch_sim")
    return argparse.Namespace(**{**base, **kw})


@settings(max_examples=200, deadline=None, derandomize=True)
@given(seed=st.one_of(st.integers(), st.sampled_from([-2**63 - 1, -2**63, 2**63 - 1, 2**63, 2**66])))
def test_sim_seed_is_checked_at_the_int64_edges(seed):
    """The node's `seed` is an int64 ROS parameter: outside that range rclpy failed with
    "<function ParameterValue.double_value ...> returned a result with an exception set"."""
    from fetch_sim_node.cli import check_args
    problem = check_args(_sim_args(seed=seed))
    if -2**63 <= seed <= 2**63 - 1:
        assert problem is None
    else:
        assert problem.startswith("seed must be an integer in") and len(problem) < 200


@settings(max_examples=200, deadline=None, derandomize=True)
@given(value=st.one_of(st.integers(-5, 300).map(str), st.text(max_size=6),
                       st.sampled_from(["", "0", "101", "232", "233", "-1", " 5", "5 ", "0x10", "010", "08", "1e2", "²"])))
def test_ros_domain_id_is_checked_before_anything_starts(value):
    """DDS accepts domain ids 0..232 (unset or empty: 0); anything else was a DDS log line and
    exit 1, or an rcl traceback, after a simulator had started."""
    from fetch_sim_node.interface import check_ros_domain
    decimal = value.isascii() and value.isdigit() and (value == "0" or not value.startswith("0"))
    valid = value == "" or (decimal and int(value) <= 232)
    if valid:
        check_ros_domain({"ROS_DOMAIN_ID": value})
    else:
        with pytest.raises(ValueError, match=r"ROS_DOMAIN_ID=.* is not a ROS domain id: .*0\.\.232"):
            check_ros_domain({"ROS_DOMAIN_ID": value})
    check_ros_domain({})  # unset


@pytest.mark.parametrize("args,env,needle", [
    (["--seed", str(2**66)], {}, "seed must be an integer in"),
    (["--namespace", "/9bad"], {}, "'/9bad' is not a valid ROS namespace"),
    ([], {"ROS_DOMAIN_ID": "233"}, "ROS_DOMAIN_ID='233' is not a ROS domain id"),
])
def test_sim_command_refuses_bad_arguments_with_one_error_line(args, env, needle):
    import os
    import subprocess
    r = subprocess.run([sys.executable, "-m", "gargaml_learner.cli", "sim", *args], capture_output=True, text=True,
                       timeout=60, env={**os.environ, **env})
    assert r.returncode == 2, r.stdout + r.stderr
    assert r.stderr.strip().startswith("error: ") and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert needle in r.stderr and "Traceback" not in r.stderr + r.stdout
