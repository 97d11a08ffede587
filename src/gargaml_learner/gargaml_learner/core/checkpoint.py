"""Checkpoint files: ``torch.save`` of state dicts + plain data, read back with
``torch.load(weights_only=True)`` (no arbitrary pickles). Numpy arrays are stored
as tensors. A file that is missing, truncated, not a torch file, or a torch
file of another program raises :class:`CheckpointError`.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from ..files import atomic_output
from ..safe_yaml import short

FORMAT = "gargaml-checkpoint"
POLICY_FORMAT = "gargaml-policy"   # a run's actor and normaliser only (``run_dir.policy_state``)
VERSION = 1


class CheckpointError(RuntimeError):
    """The file is not a (readable) GARGAML checkpoint."""


def save_checkpoint(path: str | os.PathLike, payload: dict[str, Any], fmt: str = FORMAT) -> Path:
    """Atomically write ``payload`` (plus format/version tags; ``fmt``: FORMAT or POLICY_FORMAT) to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # fsync: the checkpoint is a resumed run's commit point, on disk before it counts; a failed
    # write (a full disk) leaves the previous checkpoint and no .tmp
    with atomic_output(path, "wb", fsync=True) as f:
        torch.save({"format": fmt, "version": VERSION, **payload}, f)
    return path


def load_checkpoint(path: str | os.PathLike, fmt: str = FORMAT) -> dict[str, Any]:
    """Read a checkpoint written by :func:`save_checkpoint` with format ``fmt`` (weights_only)."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint {path} does not exist")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # truncated zip, pickle of foreign objects, not a torch file ...
        raise CheckpointError(f"{path} is not a readable GARGAML checkpoint "
                              f"({type(e).__name__}: {str(e).splitlines()[0][:200] if str(e) else ''})") from e
    if not isinstance(data, dict) or data.get("format") != fmt:
        what = "policy file" if fmt == POLICY_FORMAT else "checkpoint"
        raise CheckpointError(f"{path} is a torch file but not a GARGAML {what} (no format={fmt!r} tag)")
    _check_version(path, data.get("version"))
    return data


def _check_version(path: Path, version: Any) -> None:
    """The version tag must be an integer this program writes or reads (1 .. VERSION); a
    damaged tag (1.5, -1, a string, none) is refused rather than rounded into a valid one."""
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        raise CheckpointError(f"{path} has a damaged checkpoint version ({short(version, 40)}; expected an integer "
                              f"in [1, {VERSION}])")
    if version > VERSION:
        raise CheckpointError(f"{path} has checkpoint version {version}, newer than supported {VERSION}")


@dataclass
class PolicyState:
    """The acting part of a run: its config (a dict), obs_dim, the actor's and the normaliser's
    state dicts, and the epoch / env steps it was saved at."""

    config: dict
    obs_dim: int
    actor: dict
    normalizer: dict
    epoch: int
    env_steps: int


def read_policy(path: str | os.PathLike) -> PolicyState:
    """The policy of a policy file (``policy.pt``) or of a training checkpoint; CheckpointError
    naming the file if it is neither."""
    path = Path(path)
    try:
        state = load_checkpoint(path, fmt=POLICY_FORMAT)
        actor, normalizer = state.get("actor"), state.get("normalizer")
    except CheckpointError:
        state = load_checkpoint(path)  # raises its own error when the file is neither
        algorithm = state.get("algorithm") or {}
        actor, normalizer = (algorithm.get("sac") or {}).get("actor"), algorithm.get("normalizer")
    try:
        info = state["trainer"]
        policy = PolicyState(dict(state["config"]), int(info["obs_dim"]), dict(actor), dict(normalizer),
                             int(info["epoch"]), int(info["env_steps"]))
    except (KeyError, TypeError, ValueError) as e:
        raise CheckpointError(f"{path}: not a usable gargaml policy (missing or damaged {e})") from None
    return policy


# what a fine-tuning run reads of its init's checkpoint (Trainer: obs_dim; load_initialisation: the
# SAC networks and temperature, weights only, and the normaliser); the rest (replay buffers, optimiser
# states, RNG) is only needed to resume the run itself, and is about 94 % of the file
INIT_ALGORITHM_KEYS = ("sac", "normalizer", "obs_dim", "grad_updates")
INIT_SAC_KEYS = ("actor", "critic", "critic_target", "log_alpha")
INIT_ONLY = "init_only"   # the tag of such a file: a fine-tuning init that cannot resume training


def init_state(state: dict[str, Any], path: str | os.PathLike = "checkpoint") -> dict[str, Any]:
    """The fine-tuning init of a training checkpoint's ``state``: its config, trainer counters and
    history, and of its algorithm only INIT_ALGORITHM_KEYS (SAC weights without optimisers), tagged
    INIT_ONLY. A fine-tuning run started from it is the run started from the whole checkpoint.
    CheckpointError when ``state`` is not a training checkpoint."""
    try:
        algorithm = state["algorithm"]
        sac = {k: algorithm["sac"][k] for k in INIT_SAC_KEYS}
        slim = {k: algorithm[k] for k in INIT_ALGORITHM_KEYS if k != "sac"}
        info = {"config": state["config"], "algorithm_name": state["algorithm_name"], "trainer": state["trainer"],
                "history": state.get("history", [])}
    except (KeyError, TypeError) as e:
        raise CheckpointError(f"{path}: not a training checkpoint with SAC networks (missing {e})") from None
    return {**info, "algorithm": {"sac": sac, **slim}, INIT_ONLY: True}


def save_init(checkpoint: str | os.PathLike, dst: str | os.PathLike, **tags: Any) -> Path:
    """Write the fine-tuning init of the training checkpoint ``checkpoint`` to ``dst`` (atomically),
    with ``tags`` (plain data, e.g. which results it belongs to) beside it."""
    return save_checkpoint(dst, {**init_state(load_checkpoint(checkpoint), checkpoint), **tags})
