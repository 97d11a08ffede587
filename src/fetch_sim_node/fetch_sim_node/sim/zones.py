"""Goal zones of the paper's first experiment.

The x-y plane of a task's goal region is split into four quadrants around its
centre O = (cx, cy), the goal-sampling centre (the initial gripper x-y for
Reach, Push and PickAndPlace; for Slide the initial gripper x-y plus the
target offset [0.4, 0]). With offsets dx = x - cx, dy = y - cy:

    A: dx >= 0, dy >= 0        B: dx < 0, dy >= 0
    C: dx < 0,  dy < 0         D: dx >= 0, dy < 0

    y ^
      |  B  |  A
    --+-----O-----> x
      |  C  |  D

Zones A, B, C are for training and D for testing. Goal split "train" samples
uniformly over A u B u C (a zone uniformly among the three, then uniformly
within that zone's quarter of the target-range square), "test" uniformly over
D and "all" uniformly over the whole square (exactly the reference sampler).
The z coordinate is sampled as in the reference for every split.
"""
from __future__ import annotations

import numpy as np

ZONES = ("A", "B", "C", "D")
TRAIN_ZONES = ("A", "B", "C")
TEST_ZONES = ("D",)
GOAL_SPLITS = ("train", "test", "all")

# zone -> (sign of dx, sign of dy)
ZONE_SIGNS = {"A": (1.0, 1.0), "B": (-1.0, 1.0), "C": (-1.0, -1.0), "D": (1.0, -1.0)}
SPLIT_ZONES = {"train": TRAIN_ZONES, "test": TEST_ZONES, "all": ZONES}


def zone_of(xy, centre) -> np.ndarray:
    """Zone letter(s) of point(s) `xy` ([..., >=2]) around `centre` ([2])."""
    xy = np.asarray(xy, dtype=np.float64)
    dx = xy[..., 0] - centre[0]
    dy = xy[..., 1] - centre[1]
    right = dx >= 0
    up = dy >= 0
    out = np.where(up, np.where(right, "A", "B"), np.where(right, "D", "C"))
    return out if out.ndim else out.item()


def sample_xy_offset(rng: np.random.Generator, u: np.ndarray, split: str, target_range: float) -> None:
    """Map the reference's uniform draw `u` ([3], in [-r, r)) into `split` in place.

    "all" leaves u unchanged (the reference sampler, bit for bit). Otherwise a
    zone is chosen uniformly among the split's zones (one extra draw for
    "train") and |u[0]|, |u[1]| get the zone's signs, which keeps the offset
    uniform within the zone's quarter of the square.
    """
    if split == "all":
        return
    zones = SPLIT_ZONES[split]
    zone = zones[int(rng.integers(len(zones)))] if len(zones) > 1 else zones[0]
    sx, sy = ZONE_SIGNS[zone]
    ax, ay = abs(u[0]), abs(u[1])
    # a negative side must be strictly negative: map an exact 0 to -r
    u[0] = ax if sx > 0 else (-ax if ax > 0 else -target_range)
    u[1] = ay if sy > 0 else (-ay if ay > 0 else -target_range)
