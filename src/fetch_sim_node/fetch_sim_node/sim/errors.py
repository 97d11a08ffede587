"""Exceptions raised by the simulator (all are `ValueError`s)."""
from __future__ import annotations


class SimError(ValueError):
    """Base class of the simulator's input errors."""


class InvalidActionError(SimError):
    """An action that is not a finite array of shape [4] (or [N, 4] batched)."""


class UnknownTaskError(SimError):
    """A task name that is not one of `TASKS`; the message lists the valid ones."""


class UnknownGoalSplitError(SimError):
    """A goal split that is not one of `GOAL_SPLITS`."""


class GoalOutOfWorkspaceError(SimError):
    """A goal that is not finite or lies outside the task's workspace box."""
