"""Parity with gymnasium-robotics 1.4.2 FetchReach/Push/Slide/PickAndPlace-v4, run beside ours.

Ours is an independent re-implementation on the plain `mujoco` bindings (the
simulator never imports gymnasium_robotics); here the reference runs in the
same process on the same MJCF files. Where we deliberately differ, the tests
assert the difference and say so:

- reward: ours is binary 1 (reached) / 0 (paper convention); theirs -1 / 0.
  Ours with reward_type="negative" equals theirs. Success: ours is d <= 0.05,
  theirs d < 0.05 (identical except exactly at 0.05 m).
- solved starts: by default we resample the goal until the start is not
  solved (the HER paper's choice); theirs starts ~6% of Push episodes solved.
  With resample_solved=False and goal_split="all" our reset consumes the
  generator exactly like theirs, so the same seed gives the same episode.
- goal zones: goal_split "train"/"test" restrict goals to zones ABC / D;
  theirs (= our "all") samples the whole square.
"""
from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
try:
    import fetch_sim_node.sim  # noqa: F401
except ImportError:  # checkout without the colcon overlay
    sys.path.insert(0, str(ROOT / "src" / "fetch_sim_node"))

from fetch_sim_node.sim import TASKS, FetchEnv, goal_success, zone_of  # noqa: E402

gym = pytest.importorskip("gymnasium")
gymnasium_robotics = pytest.importorskip("gymnasium_robotics")

pytestmark = pytest.mark.parity

TRAJ_ATOL = 1e-9   # measured: <= 5e-16 (same operations on the same model)
STEPS = 50


def _ref(task):
    warnings.filterwarnings("ignore")
    gym.register_envs(gymnasium_robotics)
    return gym.make(f"{task}-v4").unwrapped


@pytest.fixture(scope="module")
def refs():
    return {t: _ref(t) for t in TASKS}


def _close(a, b, atol=TRAJ_ATOL):
    for k in ("observation", "achieved_goal", "desired_goal"):
        np.testing.assert_allclose(a[k], b[k], rtol=0, atol=atol, err_msg=k)


@pytest.mark.parametrize("task", TASKS)
def test_layout_and_initial_state(refs, task):
    ref = refs[task]
    ours = FetchEnv(task, seed=0)
    assert ref.observation_space["observation"].shape == (ours.observation_size,)
    assert ref.observation_space["desired_goal"].shape == (3,)
    assert ref.action_space.shape == (4,)
    assert ref.dt == pytest.approx(ours.dt)
    np.testing.assert_allclose(ref.initial_gripper_xpos, ours.initial_gripper_xpos, atol=1e-12)
    if ref.has_object:
        assert ref.height_offset == pytest.approx(ours._task.height_offset, abs=1e-12)


@pytest.mark.parametrize("task", TASKS)
def test_same_seed_same_trajectory(refs, task):
    """resample_solved=False, goal_split="all": identical episodes for the same seed."""
    ref = refs[task]
    ours = FetchEnv(task, resample_solved=False)
    for seed in (0, 1, 2):
        ro, _ = ref.reset(seed=seed)
        oo = ours.reset(seed=seed)
        _close(ro, oo, atol=1e-12)
        rng = np.random.default_rng(100 + seed)
        for _ in range(STEPS):
            a = rng.uniform(-1.5, 1.5, size=4)  # out-of-range parts are clipped by both
            ro, rr, _, _, info = ref.step(a)
            oo, r, s = ours.step(a)
            _close(ro, oo)
            d = np.linalg.norm(oo["achieved_goal"] - oo["desired_goal"])
            if abs(d - 0.05) > 1e-9:
                # DIFFERENCE: reward 1/0 here vs -1/0 there; success agrees off the boundary
                assert r == float(rr) + 1.0
                assert s == bool(info["is_success"])


@pytest.mark.parametrize("task", ["FetchPush", "FetchPickAndPlace", "FetchSlide"])
def test_copy_reference_episode_via_hook(refs, task):
    """Our default env (resampling on), given their sampled object and goal, follows them."""
    ref = refs[task]
    ours = FetchEnv(task, reward_type="negative", seed=12345)
    ro, _ = ref.reset(seed=7)
    obj_xy = ro["observation"][3:5].copy()
    oo = ours.reset(object_xy=obj_xy, goal=ro["desired_goal"])
    _close(ro, oo, atol=1e-12)
    rng = np.random.default_rng(3)
    for _ in range(STEPS):
        a = rng.uniform(-1, 1, size=4)
        ro, rr, _, _, _ = ref.step(a)
        oo, r, _ = ours.step(a)
        _close(ro, oo)
        if abs(np.linalg.norm(oo["achieved_goal"] - oo["desired_goal"]) - 0.05) > 1e-9:
            assert r == float(rr)  # reward_type="negative" == their sparse reward


def test_scripted_push_matches_reference(refs):
    """A closed-loop (scripted) trajectory stays together too: contacts included."""
    from fetch_sim_node.sim.scripted import push

    ref = refs["FetchPush"]
    ours = FetchEnv("FetchPush", resample_solved=False)
    ro, _ = ref.reset(seed=4)
    oo = ours.reset(seed=4)
    for _ in range(STEPS):
        a = push(oo)
        ro, _, _, _, _ = ref.step(a)
        oo, _, _ = ours.step(a)
        _close(ro, oo, atol=1e-8)


@pytest.mark.parametrize("task", TASKS)
def test_reset_distributions(refs, task):
    """Our default resets (resampling on) cover the same goal / object ranges as theirs."""
    ref = refs[task]
    n = 400
    ours = FetchEnv(task, seed=0)
    rg, ra, og, oa = [], [], [], []
    for i in range(n):
        r, _ = ref.reset(seed=10_000 + i)
        o = ours.reset()
        rg.append(r["desired_goal"])
        ra.append(r["achieved_goal"])
        og.append(o["desired_goal"])
        oa.append(o["achieved_goal"])
    rg, ra, og, oa = map(np.array, (rg, ra, og, oa))
    rng_ = ref.target_range
    np.testing.assert_allclose(og.min(0), rg.min(0), atol=0.03 * rng_ / 0.15)
    np.testing.assert_allclose(og.max(0), rg.max(0), atol=0.03 * rng_ / 0.15)
    np.testing.assert_allclose(og.mean(0), rg.mean(0), atol=0.025 * rng_ / 0.15)
    np.testing.assert_allclose(og.std(0), rg.std(0), rtol=0.15, atol=1e-6)
    if ref.has_object:
        np.testing.assert_allclose(oa.min(0), ra.min(0), atol=0.02)
        np.testing.assert_allclose(oa.max(0), ra.max(0), atol=0.02)
        np.testing.assert_allclose(oa.mean(0), ra.mean(0), atol=0.02)
    # DIFFERENCE: theirs may start solved, ours never does by default
    assert not goal_success(oa, og).any()
    if task == "FetchPush":
        assert goal_success(ra, rg).mean() > 0.01


def test_zones_differ_from_reference_by_design(refs):
    """DIFFERENCE: their goals fall in all four zones (~25% in the test zone D);
    our "train" split never produces a D goal, "test" only D goals."""
    ref = refs["FetchPush"]
    centre = ref.initial_gripper_xpos[:2]
    rz = np.array([zone_of(ref.reset(seed=i)[0]["desired_goal"][:2], centre) for i in range(400)])
    assert 0.18 < np.mean(rz == "D") < 0.32
    train = FetchEnv("FetchPush", goal_split="train", seed=0)
    tz = np.array([zone_of(train.reset()["desired_goal"][:2], centre) for _ in range(400)])
    assert not np.any(tz == "D")
    test = FetchEnv("FetchPush", goal_split="test", seed=0)
    assert all(zone_of(test.reset()["desired_goal"][:2], centre) == "D" for _ in range(100))
