"""The Fetch tasks: constants, goal sampling, object placement, reset.

Constants follow gymnasium-robotics v4 (`envs/fetch/{reach,push,slide,
pick_and_place}.py` and `fetch_env.py`). The goal reward lives in reward.py,
once: `goal_reward` / `goal_success`; HER in the learner uses the same functions.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import GoalOutOfWorkspaceError, UnknownGoalSplitError, UnknownTaskError
from .physics import FetchPhysics, ModelSetup, load_setup
from .reward import DISTANCE_THRESHOLD, goal_success
from .sizes import observation_size
from .zones import GOAL_SPLITS, sample_xy_offset

TASKS = ("FetchReach", "FetchPush", "FetchSlide", "FetchPickAndPlace")
MAX_EPISODE_STEPS = 50
MAX_GOAL_RESAMPLES = 1000


# ------------------------------------------------------------------ the tasks
@dataclass(frozen=True)
class TaskSpec:
    name: str
    xml: str
    has_object: bool
    block_gripper: bool
    gripper_extra_height: float
    target_in_the_air: bool
    target_offset: tuple
    obj_range: float
    target_range: float
    initial_qpos: dict = field(hash=False)
    # documented workspace box for set_goal: ((xmin, xmax), (ymin, ymax), (zmin, zmax))
    workspace: tuple = ()
    distance_threshold: float = DISTANCE_THRESHOLD

    @property
    def observation_size(self) -> int:
        return observation_size(self.has_object)


# Reach/Push/PickAndPlace table: centre (1.3, 0.75), half sizes 0.25 x 0.35, top z 0.4.
# Slide table: centre (1.32441906, 0.75018422), half sizes 0.625 x 0.45, top z 0.4.
# Workspace = the table top in x-y, z from 0.38 (just below the top: the
# reference samples Reach goals down to ~0.385) to 0.90 (above the highest
# PickAndPlace goal, ~0.875). Every goal the samplers produce lies inside.
_SMALL_TABLE_BOX = ((1.05, 1.55), (0.40, 1.10), (0.38, 0.90))
_SLIDE_TABLE_BOX = ((0.70, 1.949), (0.30, 1.20), (0.38, 0.90))

SPECS = {
    "FetchReach": TaskSpec(
        "FetchReach", "reach.xml", has_object=False, block_gripper=True,
        gripper_extra_height=0.2, target_in_the_air=True, target_offset=(0.0, 0.0, 0.0),
        obj_range=0.15, target_range=0.15,
        initial_qpos={"robot0:slide0": 0.4049, "robot0:slide1": 0.48, "robot0:slide2": 0.0},
        workspace=_SMALL_TABLE_BOX),
    "FetchPush": TaskSpec(
        "FetchPush", "push.xml", has_object=True, block_gripper=True,
        gripper_extra_height=0.0, target_in_the_air=False, target_offset=(0.0, 0.0, 0.0),
        obj_range=0.15, target_range=0.15,
        initial_qpos={"robot0:slide0": 0.405, "robot0:slide1": 0.48, "robot0:slide2": 0.0,
                      "object0:joint": [1.25, 0.53, 0.4, 1.0, 0.0, 0.0, 0.0]},
        workspace=_SMALL_TABLE_BOX),
    "FetchSlide": TaskSpec(
        "FetchSlide", "slide.xml", has_object=True, block_gripper=True,
        gripper_extra_height=-0.02, target_in_the_air=False, target_offset=(0.4, 0.0, 0.0),
        obj_range=0.1, target_range=0.3,
        initial_qpos={"robot0:slide0": 0.05, "robot0:slide1": 0.48, "robot0:slide2": 0.0,
                      "object0:joint": [1.7, 1.1, 0.41, 1.0, 0.0, 0.0, 0.0]},
        workspace=_SLIDE_TABLE_BOX),
    "FetchPickAndPlace": TaskSpec(
        "FetchPickAndPlace", "pick_and_place.xml", has_object=True, block_gripper=False,
        gripper_extra_height=0.2, target_in_the_air=True, target_offset=(0.0, 0.0, 0.0),
        obj_range=0.15, target_range=0.15,
        initial_qpos={"robot0:slide0": 0.405, "robot0:slide1": 0.48, "robot0:slide2": 0.0,
                      "object0:joint": [1.25, 0.53, 0.4, 1.0, 0.0, 0.0, 0.0]},
        workspace=_SMALL_TABLE_BOX),
}

_SETUPS: dict[str, ModelSetup] = {}


def check_task(task: str) -> str:
    """`task`, if it is one of TASKS; else UnknownTaskError listing them (a long name cut to 80 characters).
    The one check of a task name, for the simulator and the learner alike."""
    if not isinstance(task, str) or task not in SPECS:
        name = repr(task[:81]) if isinstance(task, str) else repr(task)
        name = name if len(name) <= 80 else name[:80] + "..."
        raise UnknownTaskError(f"unknown task {name}; valid tasks: {', '.join(TASKS)}")
    return task


def check_goal_split(split: str) -> str:
    if split not in GOAL_SPLITS:
        raise UnknownGoalSplitError(f"unknown goal split {split!r}; valid: {', '.join(GOAL_SPLITS)}")
    return split


def get_setup(task: str) -> ModelSetup:
    """The task's model, loaded and settled once per process (shared, read-only)."""
    check_task(task)
    if task not in _SETUPS:
        spec = SPECS[task]
        _SETUPS[task] = load_setup(spec.xml, spec.initial_qpos, spec.gripper_extra_height)
    return _SETUPS[task]


class Task:
    """Per-task reset logic on top of a `FetchPhysics` (dm_control-style task)."""

    def __init__(self, name: str, goal_split: str = "all", resample_solved: bool = True):
        self.spec = SPECS[check_task(name)]
        self.name = name
        self.goal_split = check_goal_split(goal_split)
        self.resample_solved = bool(resample_solved)
        self.setup = get_setup(name)
        self.initial_gripper_xpos = self.setup.initial_gripper_xpos.copy()
        self.height_offset = self.setup.object_height
        self.target_offset = np.array(self.spec.target_offset, dtype=np.float64)
        # the goal-sampling centre O (x-y) of the zones
        self.goal_centre = self.initial_gripper_xpos[:2] + self.target_offset[:2]
        self.observation_size = self.spec.observation_size
        ws = np.array(self.spec.workspace, dtype=np.float64)
        self.workspace_low, self.workspace_high = ws[:, 0].copy(), ws[:, 1].copy()

    def make_physics(self) -> FetchPhysics:
        return FetchPhysics(self.setup, self.spec.block_gripper)

    # ------------------------------------------------------------- sampling
    def sample_object_xy(self, rng: np.random.Generator) -> np.ndarray | None:
        """Reference `_reset_sim`: uniform in +-obj_range around the initial gripper
        x-y, resampled until >= 0.1 m from it."""
        if not self.spec.has_object:
            return None
        g = self.initial_gripper_xpos[:2]
        xy = g
        while np.linalg.norm(xy - g) < 0.1:
            xy = g + rng.uniform(-self.spec.obj_range, self.spec.obj_range, size=2)
        return xy

    def sample_goal(self, rng: np.random.Generator) -> np.ndarray:
        """Reference `_sample_goal`, with x-y mapped into the goal split's zones."""
        r = self.spec.target_range
        u = rng.uniform(-r, r, size=3)
        sample_xy_offset(rng, u, self.goal_split, r)
        goal = self.initial_gripper_xpos[:3] + u
        if self.spec.has_object:
            goal += self.target_offset
            goal[2] = self.height_offset
            if self.spec.target_in_the_air and rng.uniform() < 0.5:
                goal[2] += rng.uniform(0, 0.45)
        return goal

    def reset(self, physics: FetchPhysics, rng: np.random.Generator,
              object_xy=None, goal=None) -> np.ndarray:
        """Reset physics and sample a goal; returns the goal.

        With `resample_solved` (default on, as in the HER paper) the goal is
        resampled while the start already satisfies it (the object, or the
        gripper for Reach, within 0.05 m of it). `object_xy` / `goal` override
        the sampling (a test hook)."""
        if object_xy is None:
            object_xy = self.sample_object_xy(rng)
        elif self.spec.has_object:  # checked before the physics is touched
            object_xy = np.asarray(object_xy, dtype=np.float64)
            if object_xy.shape != (2,) or not np.all(np.isfinite(object_xy)):
                raise ValueError(f"object_xy must be 2 finite values, got {object_xy.tolist()}")
        else:
            raise ValueError(f"{self.spec.name} has no object: object_xy must be None")
        physics.reset(object_xy)
        if goal is not None:
            return np.array(goal, dtype=np.float64)
        ag = physics.achieved_goal()
        goal = self.sample_goal(rng)
        if self.resample_solved:
            for _ in range(MAX_GOAL_RESAMPLES):
                if not goal_success(ag, goal):
                    break
                goal = self.sample_goal(rng)
        return goal

    # ------------------------------------------------------------ workspace
    def check_goal(self, goal) -> np.ndarray:
        g = np.asarray(goal, dtype=np.float64)
        if g.shape != (3,):
            raise GoalOutOfWorkspaceError(f"goal must have shape (3,), got {g.shape}")
        if not np.all(np.isfinite(g)):
            raise GoalOutOfWorkspaceError(f"goal must be finite, got {g.tolist()}")
        if np.any(g < self.workspace_low) or np.any(g > self.workspace_high):
            box = ", ".join(f"{a:.3f}..{b:.3f}" for a, b in zip(self.workspace_low, self.workspace_high))
            raise GoalOutOfWorkspaceError(
                f"goal {g.tolist()} outside the {self.name} workspace box (x, y, z) = ({box})")
        return g.copy()
