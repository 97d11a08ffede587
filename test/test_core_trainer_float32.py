"""A float32 training run stays bit-identical to the one recorded before the run-cost work (issue 25).

A short fixed-seed FetchPush run (in-process simulator, the budget preset's schedule made small)
is reduced to one SHA-256 of its metrics (wall time left out) and of every parameter and
optimiser state it ends with. ``data/float32_run_digests.json`` holds the digests that the code
of main 5e07c9d gave, per torch version and CPU capability (kernels, compiled ones above all,
differ between CPUs: a digest recorded on one does not bind another; there the test skips).
Record a machine's digests from a checkout of that commit:

    PYTHONPATH=<checkout>/src/gargaml_learner:<checkout>/src/fetch_sim_node \\
        python test/test_core_trainer_float32.py --record
"""
from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from gargaml_learner.core import Trainer, load_config
from gargaml_learner.envs import make_env

DIGESTS = Path(__file__).parent / "data" / "float32_run_digests.json"
SMALL = ["task=FetchPush", "precision=float32", "num_envs=2", "cycles=2", "episodes_per_epoch=4",
         "gradient_updates=3", "batch_size=64", "eval_episodes=2", "epochs=2", "progress=false",
         "buffer_size=2000"]
UPDATES = ("autograd", "manual", "compiled")


def machine_key() -> str:
    return f"torch {torch.__version__}, {torch.backends.cpu.get_cpu_capability()}"


def run_digest(update: str) -> str:
    """SHA-256 of a 2-epoch budget-like Push run's metrics and final states (float32, one thread)."""
    torch.set_num_threads(1)
    cfg = load_config("budget", [*SMALL, f"sac_update={update}"])
    trainer = Trainer(cfg, make_env(cfg), run_dir=None)
    rows = trainer.train()
    h = hashlib.sha256()
    for row in rows:
        h.update(repr(sorted((k, v) for k, v in row.items() if k != "wall_time_s")).encode())
    state = trainer.algo.state_dict(include_buffers=False)
    for name, value in _flatten(state["sac"]):
        h.update(name.encode())
        h.update(value.detach().cpu().contiguous().numpy().tobytes() if torch.is_tensor(value)
                 else repr(value).encode())
    for name, value in _flatten(state["normalizer"]):
        h.update(name.encode())
        h.update(np.asarray(value.numpy() if torch.is_tensor(value) else value).tobytes())
    return h.hexdigest()


def _flatten(obj, prefix=""):
    if isinstance(obj, dict):
        for k in sorted(obj, key=str):
            yield from _flatten(obj[k], f"{prefix}/{k}")
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            yield from _flatten(v, f"{prefix}/{i}")
    else:
        yield prefix, obj


def recorded(update: str) -> str:
    digests = json.loads(DIGESTS.read_text()) if DIGESTS.exists() else {}
    digest = digests.get(machine_key(), {}).get(update)
    if digest is None:
        pytest.skip(f"no float32 digest recorded for {machine_key()} ({DIGESTS.name})")
    return digest


@pytest.mark.parametrize("update", [u if u != "compiled" else pytest.param(u, marks=pytest.mark.slow)
                                    for u in UPDATES])
def test_float32_run_is_bit_identical_to_the_recorded_one(update):
    assert run_digest(update) == recorded(update)


if __name__ == "__main__" and "--record" in sys.argv:
    digests = json.loads(DIGESTS.read_text()) if DIGESTS.exists() else {}
    digests[machine_key()] = {u: run_digest(u) for u in UPDATES}
    DIGESTS.parent.mkdir(exist_ok=True)
    DIGESTS.write_text(json.dumps(digests, indent=2, sort_keys=True) + "\n")
    print(json.dumps(digests[machine_key()], indent=2))
