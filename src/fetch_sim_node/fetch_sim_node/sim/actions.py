"""The one action check of the project (no MuJoCo here, so the learner's ROS
client checks its actions with the same rules as the simulator without loading
the physics)."""
from __future__ import annotations

import numpy as np

from .sizes import ACTION_SIZE
from .errors import InvalidActionError


def validate_action(action, batch: int | None = None) -> np.ndarray:
    """A finite float64 copy of `action` clipped to [-1, 1]; else InvalidActionError.
    Shape [4], or [batch, 4] when `batch` is given."""
    try:
        kind = np.asarray(action).dtype.kind
        if kind not in "biufO":  # no strings, complex (would drop the imaginary part), dates
            raise TypeError(f"dtype kind {kind!r}")
        a = np.array(action, dtype=np.float64)
    except (TypeError, ValueError, OverflowError) as exc:
        raise InvalidActionError(f"action is not a numeric array: {exc}") from None
    shape = (ACTION_SIZE,) if batch is None else (batch, ACTION_SIZE)
    if a.shape != shape:
        raise InvalidActionError(f"action must have shape {shape}, got {a.shape}")
    if not np.isfinite(a).all():
        raise InvalidActionError("action contains NaN or inf")
    np.clip(a, -1.0, 1.0, out=a)
    return a
