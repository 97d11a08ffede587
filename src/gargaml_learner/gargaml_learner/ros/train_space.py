"""Free disk space, checked before a run starts (ros/train_plan.py calls `check_free_space`).

A run needs room for two checkpoints at once (the new one is written beside the
old one, then renamed over it) and for one bag split (an epoch of experience).
Both are estimated from the config, or measured from a resumed run's own files.
A run refused here has started nothing and written nothing. Checkpoints grow
with the replay buffer, so a long run can still fill the disk later: then the
failed write stops it with an `error:` line, leaves no temporary file and the
last checkpoint intact, and `--resume` continues once space is freed.
"""
from __future__ import annotations

import os
import shutil
from pathlib import Path

OBS_DIM_BOUND = 25    # the largest Fetch observation (Push, Slide, PickAndPlace)
GOAL_DIM, ACTION_DIM = 3, 4
BAG_BYTES_PER_STEP = 2048  # per env step: transition + lockstep traffic, before compression (generous)
NETWORK_COPIES = 8     # actor, 2 critics and their targets, with Adam's two moments: a generous bound


def checkpoint_bytes(cfg, epoch: int) -> int:
    """Expected size of the checkpoint written after `epoch` (1-based) epochs."""
    inputs = OBS_DIM_BOUND + GOAL_DIM
    sizes = [inputs + ACTION_DIM, *cfg.hidden_sizes, 2 * ACTION_DIM]
    params = sum((a + 1) * b for a, b in zip(sizes, sizes[1:]))
    networks = 4 * params * NETWORK_COPIES
    if not cfg.checkpoint_buffer:
        return networks
    T = cfg.max_episode_steps
    per_episode = 4 * ((T + 1) * (OBS_DIM_BOUND + GOAL_DIM) + GOAL_DIM + T * ACTION_DIM) + 16
    episodes = min(epoch * cfg.env_steps_per_epoch // T, cfg.buffer_size // T) * len(cfg.tasks)
    return networks + episodes * per_episode


def split_bytes(cfg) -> int:
    """Expected size of one epoch's bag split (training and evaluation steps)."""
    eval_steps = cfg.eval_episodes * cfg.max_episode_steps * len(cfg.eval_tasks or [cfg.evaluation_task])
    return (cfg.env_steps_per_epoch + eval_steps) * BAG_BYTES_PER_STEP


def needed_bytes(plan) -> dict[Path, int]:
    """Bytes each of the run's directories needs, keyed by the directory."""
    epoch = (plan.resume_epoch or 0) + 1
    checkpoint = max(checkpoint_bytes(plan.cfg, epoch), _file_size(plan.run_dir / "checkpoints" / "last.pt"))
    needs = {plan.run_dir: 2 * checkpoint}
    if plan.bag_dir is not None:
        largest = max((_file_size(p) for p in plan.bag_dir.glob("*.mcap")), default=0)
        needs[plan.bag_dir] = max(split_bytes(plan.cfg), largest)
    return needs


def shortfall(needs: dict[Path, int]) -> str | None:
    """Why there is not enough space (one sentence), or None. Directories on one filesystem
    share its free space."""
    by_device: dict[int, tuple[Path, int]] = {}
    for path, need in needs.items():
        existing = nearest_existing(path)
        device = os.stat(existing).st_dev
        where, total = by_device.get(device, (existing, 0))
        by_device[device] = (where, total + need)
    for where, need in by_device.values():
        free = shutil.disk_usage(where).free
        if free < need:
            return f"{format_bytes(free)} free on {where}, the run needs about {format_bytes(need)}"
    return None


def nearest_existing(path: Path) -> Path:
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def format_bytes(n: int) -> str:
    if n < 1024:
        return f"{n} B"
    for unit in ("KB", "MB"):
        n /= 1024
        if n < 1024:
            return f"{n:.1f} {unit}"
    return f"{n / 1024:.1f} GB"


def _file_size(path: Path) -> int:
    try:
        return path.stat().st_size
    except OSError:
        return 0
