"""FetchEnv / FetchVecEnv: the contract of docs/ARCHITECTURE.md and the task semantics."""
from __future__ import annotations

from import_scan import imported_modules
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
try:
    import fetch_sim_node.sim  # noqa: F401
except ImportError:  # checkout without the colcon overlay
    sys.path.insert(0, str(ROOT / "src" / "fetch_sim_node"))

import mujoco  # noqa: E402

from fetch_sim_node import sim  # noqa: E402
from fetch_sim_node.sim import (  # noqa: E402
    GOAL_SPLITS,
    TASKS,
    FetchEnv,
    FetchVecEnv,
    GoalOutOfWorkspaceError,
    InvalidActionError,
    UnknownTaskError,
    goal_reward,
    goal_success,
)

SIM_DIR = ROOT / "src" / "fetch_sim_node" / "fetch_sim_node" / "sim"
OBS_SIZE = {"FetchReach": 10, "FetchPush": 25, "FetchSlide": 25, "FetchPickAndPlace": 25}
INITIAL_GRIPPER = {
    "FetchReach": [1.342, 0.749, 0.535],
    "FetchPickAndPlace": [1.342, 0.749, 0.535],
    "FetchPush": [1.363, 0.749, 0.416],
    "FetchSlide": [1.013, 0.749, 0.416],
}


def _rollout(env, actions, seed):
    obs = [env.reset(seed=seed)]
    rewards, successes = [], []
    for a in actions:
        o, r, s = env.step(a)
        obs.append(o)
        rewards.append(r)
        successes.append(s)
    return obs, rewards, successes


# ------------------------------------------------------------------- contract
def test_exports():
    assert sim.TASKS == ("FetchReach", "FetchPush", "FetchSlide", "FetchPickAndPlace")
    assert sim.GOAL_SPLITS == ("train", "test", "all")
    for err in (InvalidActionError, UnknownTaskError, GoalOutOfWorkspaceError):
        assert issubclass(err, ValueError)


@pytest.mark.parametrize("task", TASKS)
def test_attributes_and_layout(task):
    env = FetchEnv(task, seed=0)
    assert env.task == task and env.goal_split == "all"
    assert env.observation_size == OBS_SIZE[task]
    assert (env.goal_size, env.action_size, env.max_episode_steps) == (3, 4, 50)
    assert env.dt == pytest.approx(0.04)
    obs = env.reset()
    assert set(obs) == {"observation", "achieved_goal", "desired_goal"}
    assert obs["observation"].shape == (OBS_SIZE[task],)
    assert obs["observation"].dtype == np.float64
    assert obs["achieved_goal"].shape == (3,) and obs["desired_goal"].shape == (3,)
    assert env.episode_step == 0
    o, r, s = env.step(np.zeros(4))
    assert isinstance(r, float) and isinstance(s, bool)
    assert env.episode_step == 1
    ob = o["observation"]
    # layout: grip_pos first; achieved goal = gripper (Reach) or object (others)
    if task == "FetchReach":
        np.testing.assert_array_equal(o["achieved_goal"], ob[0:3])
    else:
        np.testing.assert_array_equal(o["achieved_goal"], ob[3:6])
        np.testing.assert_allclose(ob[6:9], ob[3:6] - ob[0:3], atol=1e-15)  # object_rel_pos
    # returned arrays are copies: mutating them does not touch the env
    o["observation"][:] = 123.0
    o2, _, _ = env.step(np.zeros(4))
    assert not np.any(o2["observation"] == 123.0)


def test_velocities_are_dt_scaled():
    """Velocities in the observation are world-frame site velocities times dt = 0.04."""
    env = FetchEnv("FetchPush", seed=0)
    env.reset()
    m, d, p = env.model, env.data, env.physics
    for _ in range(4):
        o, _, _ = env.step([0.6, -0.4, 0.3, 0.0])
    ob = o["observation"]
    v = np.zeros(6)
    mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, p.grip_site, v, 0)
    np.testing.assert_allclose(ob[20:23], v[3:] * 0.04, atol=1e-9)  # grip_velp
    assert np.linalg.norm(ob[20:23]) > 1e-3
    vo = np.zeros(6)
    mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, p.obj_site, vo, 0)
    np.testing.assert_allclose(ob[14:17], (vo[3:] - v[3:]) * 0.04, atol=1e-9)  # object_velp (relative)
    np.testing.assert_allclose(ob[17:20], vo[:3] * 0.04, atol=1e-9)  # object_velr
    np.testing.assert_allclose(ob[23:25], d.qvel[p.finger_dadr] * 0.04, atol=1e-12)


def test_dt_25hz():
    env = FetchEnv("FetchPush", seed=0)
    assert env.physics.n_substeps == 20
    assert env.model.opt.timestep == pytest.approx(0.002)
    env.reset()
    t0 = env.data.time
    for _ in range(5):
        env.step(np.zeros(4))
    assert env.data.time - t0 == pytest.approx(5 * 0.04)
    assert 1.0 / env.dt == pytest.approx(25.0)


@pytest.mark.parametrize("task", TASKS)
def test_initial_gripper_position(task):
    env = FetchEnv(task, seed=3)
    np.testing.assert_allclose(env.initial_gripper_xpos, INITIAL_GRIPPER[task], atol=1.5e-3)
    for seed in range(3):
        obs = env.reset(seed=seed)
        np.testing.assert_allclose(obs["observation"][:3], INITIAL_GRIPPER[task], atol=1.5e-3)


@pytest.mark.parametrize("task", ["FetchReach", "FetchPush"])
def test_five_cm_per_unit_action(task):
    """The mocap target is the gripper + 0.05 * action; held, the gripper settles there.

    (Per env step the gripper covers only ~65% of it: the reference re-centres the
    mocap on the gripper at every step and the weld does not converge in 40 ms;
    the parity test checks that we match the reference there too.)"""
    env = FetchEnv(task, seed=0)
    env.reset()
    for _ in range(5):
        env.step(np.zeros(4))
    p = env.physics
    for a in ([0.5, 0, 0, 0], [0, -0.6, 0, 0], [0.3, 0.3, 0.4, 0], [1, 1, 1, 0], [-1, 0.2, -0.3, 0]):
        a = np.array(a, dtype=float)
        g0 = p.grip_pos().copy()
        p.apply_action(a)
        np.testing.assert_allclose(p.data.mocap_pos[0] - p.data.xpos[p.weld_body], 0.05 * a[:3], atol=1e-15)
        for _ in range(8):  # hold the mocap target (no re-centring)
            p.step()
        p.compute_obs()
        np.testing.assert_allclose(p.grip_pos() - g0, 0.05 * a[:3], atol=1.5e-3)
    # and through the env: out-of-range actions are clipped to 1 (5 cm)
    env.reset(seed=0)
    o_big = [env.step([7.0, 0, 0, 0])[0] for _ in range(3)][-1]
    env.reset(seed=0)
    o_one = [env.step([1.0, 0, 0, 0])[0] for _ in range(3)][-1]
    np.testing.assert_array_equal(o_big["observation"], o_one["observation"])


def test_slide_friction():
    env = FetchEnv("FetchSlide", seed=0)
    m = env.model
    for name in ("table0", "object0"):
        gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name)
        np.testing.assert_allclose(m.geom_friction[gid], [0.1, 0.005, 0.0001])
    push = FetchEnv("FetchPush", seed=0).model
    gid = mujoco.mj_name2id(push, mujoco.mjtObj.mjOBJ_GEOM, "object0")
    np.testing.assert_allclose(push.geom_friction[gid], [1.0, 0.005, 0.0001])


def test_task_constants():
    s = sim.SPECS
    assert [s[t].gripper_extra_height for t in TASKS] == [0.2, 0.0, -0.02, 0.2]
    assert [s[t].obj_range for t in TASKS] == [0.15, 0.15, 0.1, 0.15]
    assert [s[t].target_range for t in TASKS] == [0.15, 0.15, 0.3, 0.15]
    assert s["FetchSlide"].target_offset == (0.4, 0.0, 0.0)
    assert [s[t].block_gripper for t in TASKS] == [True, True, True, False]
    assert [s[t].target_in_the_air for t in TASKS] == [True, False, False, True]
    assert [s[t].has_object for t in TASKS] == [False, True, True, True]


def test_blocked_gripper_fingers_stay_closed():
    env = FetchEnv("FetchPush", seed=0)
    env.reset()
    for _ in range(5):
        o, _, _ = env.step([0.3, 0.2, 0.0, 1.0])
    np.testing.assert_array_equal(o["observation"][9:11], [0.0, 0.0])
    env = FetchEnv("FetchPickAndPlace", seed=0)
    env.reset()
    for _ in range(10):
        o, _, _ = env.step([0.0, 0.0, 0.0, 1.0])
    assert o["observation"][9] > 0.02 and o["observation"][10] > 0.02  # opened


# --------------------------------------------------------------------- reward
def test_goal_reward_threshold():
    z = np.zeros(3)
    at = np.array([0.05, 0.0, 0.0])
    past = np.array([np.nextafter(0.05, 1.0), 0.0, 0.0])
    assert goal_reward(z, at) == 1.0 and goal_success(z, at)
    assert goal_reward(z, past) == 0.0 and not goal_success(z, past)
    assert goal_reward(z, at, "negative") == 0.0 and goal_reward(z, past, "negative") == -1.0
    ag = np.zeros((2, 5, 3))
    g = np.zeros((2, 5, 3))
    g[1, :, 2] = 1.0
    r = goal_reward(ag, g)
    assert r.shape == (2, 5) and r.dtype == np.float64
    np.testing.assert_array_equal(r, [[1.0] * 5, [0.0] * 5])
    np.testing.assert_array_equal(goal_success(ag, g), r.astype(bool))
    with pytest.raises(ValueError):
        goal_reward(z, z, "dense")


@pytest.mark.parametrize("task,reward_type", [("FetchReach", "binary"), ("FetchPush", "negative")])
def test_step_reward_exactly_at_threshold(task, reward_type):
    """Replay the same step with a goal at exactly 0.05 m (in float64) and one ulp beyond."""
    env = FetchEnv(task, reward_type=reward_type, seed=0)
    a = np.array([0.2, -0.1, 0.1, 0.0])
    env.reset(seed=5)
    ag, _, _ = env.step(a)
    ag = ag["achieved_goal"]
    gx = ag[0] + 0.05
    goal = lambda x: np.array([x, ag[1], ag[2]])  # noqa: E731
    while np.linalg.norm(ag - goal(gx)) > 0.05:
        gx = np.nextafter(gx, 0.0)
    while np.linalg.norm(ag - goal(np.nextafter(gx, 9.0))) <= 0.05:
        gx = np.nextafter(gx, 9.0)
    hit = 1.0 if reward_type == "binary" else 0.0
    for x, want_success in ((gx, True), (np.nextafter(gx, 9.0), False)):
        env.reset(seed=5)
        env.set_goal(goal(x))
        o, r, s = env.step(a)
        np.testing.assert_array_equal(o["achieved_goal"], ag)
        assert s is want_success
        assert r == (hit if want_success else hit - 1.0)
        assert env.compute_reward(o["achieved_goal"], o["desired_goal"]) == r


# ---------------------------------------------------------------- determinism
@pytest.mark.parametrize("task", TASKS)
def test_determinism(task):
    rng = np.random.default_rng(1)
    actions = rng.uniform(-1.2, 1.2, size=(30, 4))
    a = _rollout(FetchEnv(task, seed=0), actions, seed=11)
    b = _rollout(FetchEnv(task, goal_split="all"), actions, seed=11)
    for oa, ob in zip(a[0], b[0]):
        for k in oa:
            np.testing.assert_array_equal(oa[k], ob[k])
    assert a[1] == b[1] and a[2] == b[2]
    # seeding at construction == seeding at the first reset
    e1, e2 = FetchEnv(task, seed=7), FetchEnv(task)
    o1, o2 = e1.reset(), e2.reset(seed=7)
    np.testing.assert_array_equal(o1["desired_goal"], o2["desired_goal"])
    np.testing.assert_array_equal(e1.reset()["desired_goal"], e2.reset()["desired_goal"])


def test_vec_env_instances_match_single_envs():
    n, seed = 3, 40
    rng = np.random.default_rng(2)
    actions = rng.uniform(-1, 1, size=(20, n, 4))
    venv = FetchVecEnv(n, task="FetchPush", goal_split="train", seed=seed)
    assert venv.num_envs == n and venv.observation_size == 25
    vo = [venv.reset()]
    vr, vs = [], []
    for a in actions:
        o, r, s = venv.step(a)
        vo.append(o)
        vr.append(r)
        vs.append(s)
    assert vo[1]["observation"].shape == (n, 25) and vr[0].shape == (n,) and vs[0].dtype == bool
    for i in range(n):
        env = FetchEnv("FetchPush", goal_split="train", seed=seed + i)
        so = [env.reset()]
        for t, a in enumerate(actions):
            o, r, s = env.step(a[i])
            so.append(o)
            assert r == vr[t][i] and s == vs[t][i]
        for t in range(len(so)):
            for k in so[t]:
                np.testing.assert_array_equal(so[t][k], vo[t][k][i])
    # reset(seed) reseeds instance i with seed + i
    np.testing.assert_array_equal(venv.reset(seed=seed)["desired_goal"], vo[0]["desired_goal"])


def test_vec_env_no_auto_reset_and_set_task():
    venv = FetchVecEnv(2, task="FetchReach", seed=0)
    venv.reset()
    for _ in range(60):
        venv.step(np.zeros((2, 4)))
    np.testing.assert_array_equal(venv.episode_step, [60, 60])
    o = venv.set_task("FetchPickAndPlace", goal_split="test", seed=3)
    assert venv.task == "FetchPickAndPlace" and venv.goal_split == "test"
    assert o["observation"].shape == (2, 25) and venv.observation_size == 25
    with pytest.raises(InvalidActionError):
        venv.step(np.zeros(4))
    with pytest.raises(UnknownTaskError):
        venv.set_task("FetchFly")


# ------------------------------------------------------------ set_task / goal
def test_set_task():
    env = FetchEnv("FetchReach", seed=0)
    env.reset()
    o = env.set_task("FetchSlide", goal_split="train", seed=1)
    assert env.task == "FetchSlide" and env.goal_split == "train" and env.observation_size == 25
    assert o["observation"].shape == (25,) and env.episode_step == 0
    env.set_task("FetchPush")
    assert env.goal_split == "train"  # kept
    with pytest.raises(UnknownTaskError) as exc:
        env.set_task("FetchJump")
    for t in TASKS:
        assert t in str(exc.value)
    assert env.task == "FetchPush"  # unchanged after the error
    with pytest.raises(ValueError):
        env.set_task("FetchReach", goal_split="validation")
    with pytest.raises(UnknownTaskError):
        FetchEnv("Reach")
    # same task/seed through set_task == fresh env
    a = env.set_task("FetchPickAndPlace", goal_split="all", seed=9)
    b = FetchEnv("FetchPickAndPlace", seed=9).reset()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])


@pytest.mark.parametrize("task", TASKS)
def test_set_task_of_the_running_task_reseeds_without_rebuilding(task):
    """A trainer's per-collection set_task with the task and split running: the instances keep
    their MjData and Task (nothing rebuilt), and what follows is bit-identical to a rebuilt
    simulation's (a fresh FetchVecEnv seeded alike), full integration state included."""
    n, seed = 2, 31
    rng = np.random.default_rng(5)
    venv = FetchVecEnv(n, task=task, goal_split="train", seed=0)
    venv.reset()
    for _ in range(25):                  # leave velocities, contacts and warmstarts behind
        venv.step(rng.uniform(-1, 1, (n, 4)))
    kept = [(e.physics, e.physics.data, e._task) for e in venv.envs]
    got = venv.set_task(task, goal_split="train", seed=seed)
    assert [(e.physics, e.physics.data, e._task) for e in venv.envs] == kept
    np.testing.assert_array_equal(venv.episode_step, np.zeros(n))
    fresh = FetchVecEnv(n, task=task, goal_split="train", seed=seed)
    want = fresh.reset()
    for episode in range(2):
        for k in want:
            assert got[k].tobytes() == want[k].tobytes(), (episode, k)
        for _ in range(30):
            a = rng.uniform(-1.2, 1.2, (n, 4))
            (got, r1, s1), (want, r2, s2) = venv.step(a), fresh.step(a)
            for k in want:
                assert got[k].tobytes() == want[k].tobytes(), k
            assert r1.tobytes() == r2.tobytes() and np.array_equal(s1, s2)
        for mine, theirs in zip(venv.envs, fresh.envs):
            assert mine.get_state()["physics"].tobytes() == theirs.get_state()["physics"].tobytes()
        fresh = FetchVecEnv(n, task=task, goal_split="train", seed=seed + 1)
        got, want = venv.set_task(task, seed=seed + 1), fresh.reset()    # the split kept: a reseed again
    assert venv.envs[0].physics is kept[0][0]
    venv.set_task(task, goal_split="test", seed=seed)    # another split: rebuilt
    assert venv.envs[0].physics is not kept[0][0] and venv.goal_split == "test"


@pytest.mark.parametrize("task", TASKS)
def test_set_goal_workspace(task):
    env = FetchEnv(task, seed=0)
    env.reset()
    lo, hi = np.array(sim.SPECS[task].workspace).T  # the documented box, (low, high) corners
    mid = (lo + hi) / 2
    o = env.set_goal(mid)
    np.testing.assert_array_equal(o["desired_goal"], mid)
    _, _, _ = env.step(np.zeros(4))
    np.testing.assert_array_equal(env.goal, mid)
    for bad in ([lo[0] - 0.01, mid[1], mid[2]], [mid[0], hi[1] + 0.01, mid[2]],
                [mid[0], mid[1], lo[2] - 0.01], [np.nan, mid[1], mid[2]], [mid[0], np.inf, mid[2]],
                [1.3, 0.7], [[1.3, 0.7, 0.5]]):
        with pytest.raises(GoalOutOfWorkspaceError):
            env.set_goal(bad)
        np.testing.assert_array_equal(env.goal, mid)
    env.set_goal(lo)
    env.set_goal(hi)  # the box is closed


@pytest.mark.parametrize("task", TASKS)
def test_sampled_goals_inside_workspace(task):
    env = FetchEnv(task, seed=0)
    lo, hi = np.array(sim.SPECS[task].workspace).T  # the documented box, (low, high) corners
    for split in GOAL_SPLITS:
        env.set_task(task, goal_split=split, seed=1)
        for _ in range(150):
            g = env.reset()["desired_goal"]
            assert np.all(g >= lo) and np.all(g <= hi), (split, g)


# ------------------------------------------------------------------ boundary
def test_sim_has_no_ros_imports():
    banned = ("rclpy", "rosidl", "std_msgs", "geometry_msgs", "gargaml_msgs", "sensor_msgs",
              "gymnasium_robotics", "gymnasium")
    for path in SIM_DIR.rglob("*.py"):
        for n in imported_modules(path):
            assert n.split(".")[0] not in banned and not n.endswith("_msgs"), (path, n)
    code = ("import sys; import fetch_sim_node.sim as s; e = s.FetchEnv('FetchPush', seed=0); e.reset();"
            "bad = [m for m in sys.modules if m.split('.')[0] in ('rclpy', 'gymnasium_robotics', 'gymnasium')];"
            "print(bad); sys.exit(1 if bad else 0)")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT / "src" / "fetch_sim_node"),
                                                        os.environ.get("PYTHONPATH", "")]))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
