"""The environment contract (core/env.py): every environment the trainer runs against satisfies
:class:`VecGoalEnv` by name, by signature and (where they can run here) by behaviour."""
from __future__ import annotations

import inspect

import numpy as np
import pytest

from gargaml_learner.core.env import VecGoalEnv
from toy_env import PointMassVecEnv

METHODS = ("reset", "step", "set_task", "set_goal", "compute_reward", "close")
ATTRIBUTES = ("num_envs", "observation_size", "goal_size", "action_size", "max_episode_steps")


def env_classes():
    from fetch_sim_node.sim import FetchVecEnv
    from gargaml_learner.ros.sim_client import RosSimClient  # rclpy is imported only by its constructor
    return {"FetchVecEnv": FetchVecEnv, "RosSimClient": RosSimClient, "PointMassVecEnv": PointMassVecEnv}


def return_kind(annotation) -> str:
    """'dict' for dict / dict[str, np.ndarray] / ObsDict, 'tuple', 'None' ... ('' when unannotated)."""
    if annotation is inspect.Signature.empty:
        return ""
    text = str(annotation).split("[")[0]
    return "dict" if text == "ObsDict" else text


def signature_violations(cls) -> list[str]:
    """Methods of ``cls`` whose parameters (names, kinds, defaults) differ from the protocol's,
    or whose return annotation, where given, is of another kind."""
    out = []
    for method in METHODS:
        want = inspect.signature(getattr(VecGoalEnv, method))
        impl = getattr(cls, method, None)
        if not callable(impl):
            out.append(f"{method}: missing")
            continue
        got = inspect.signature(impl)
        params = [[(p.name, p.kind, p.default) for p in s.parameters.values()] for s in (got, want)]
        if params[0] != params[1]:
            out.append(f"{method}{got} != {method}{want}")
        if return_kind(got.return_annotation) not in ("", return_kind(want.return_annotation)):
            out.append(f"{method} returns {got.return_annotation}, not {want.return_annotation}")
    return out


def test_protocol_lists_what_the_trainer_uses():
    members = {n for n in dir(VecGoalEnv) if not n.startswith("_")} | set(VecGoalEnv.__annotations__)
    assert members == set(METHODS) | set(ATTRIBUTES)


@pytest.mark.parametrize("name", ["FetchVecEnv", "RosSimClient", "PointMassVecEnv"])
def test_method_signatures_match_the_protocol(name):
    assert signature_violations(env_classes()[name]) == []


def test_the_signature_check_catches_drift():
    """What the two simulators' front ends once differed in: set_goal returning None."""
    class Drifted(PointMassVecEnv):
        def set_goal(self, xyz) -> None:
            pass

        def reset(self) -> dict:
            return {}
    assert sorted(v.split("(")[0].split(" ")[0] for v in signature_violations(Drifted)) == ["reset", "set_goal"]


def test_ros_client_provides_the_attributes_at_class_level():
    """Checked without starting ROS: the sizes are class attributes or properties."""
    cls = env_classes()["RosSimClient"]
    assert [attr for attr in ATTRIBUTES if not hasattr(cls, attr)] == []


@pytest.mark.parametrize("name", ["FetchVecEnv", "PointMassVecEnv"])
def test_instances_satisfy_the_protocol_and_set_goal_returns_the_obs(name):
    env = env_classes()[name](2)
    assert isinstance(env, VecGoalEnv)
    obs = env.reset(seed=3)
    assert obs["observation"].shape == (2, env.observation_size) and obs["desired_goal"].shape == (2, env.goal_size)
    goal = np.array([1.3, 0.75, 0.6])  # inside the Fetch workspace
    after = env.set_goal(goal)
    assert set(after) == {"observation", "achieved_goal", "desired_goal"}
    np.testing.assert_array_equal(after["desired_goal"], np.broadcast_to(goal, (2, 3)))
    _, rewards, successes = env.step(np.zeros((2, env.action_size)))
    assert rewards.shape == successes.shape == (2,)
    assert set(env.set_task(env.task, seed=1)) == {"observation", "achieved_goal", "desired_goal"}
    env.close()


def test_an_object_without_the_members_is_not_an_env():
    assert not isinstance(object(), VecGoalEnv)
    assert not isinstance(type("OnlySizes", (), dict.fromkeys(ATTRIBUTES, 1))(), VecGoalEnv)
