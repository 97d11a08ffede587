"""Structure fuzzing (hypothesis) of what `gargaml train --resume` reads: config.yaml,
run.yaml and the checkpoint dict. Each damaged run is refused with one TrainError (a clear
line, exit 2 from the command) or accepted when the damage left it valid; never another
exception, and nothing already on disk changes."""
from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

import pytest
import yaml

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402

from train_support import TINY, run_gargaml  # noqa: E402

FUZZ = settings(max_examples=120, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])

ANY_VALUE = st.one_of(st.none(), st.booleans(), st.integers(-2 ** 70, 2 ** 70),
                      st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12),
                      st.lists(st.integers(-5, 5), max_size=3), st.dictionaries(st.text(max_size=4), st.integers(),
                                                                                max_size=2))


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """A finished 1-epoch in-process run: its directory is copied for every example."""
    cwd = tmp_path_factory.mktemp("fuzzrun")
    res = run_gargaml("train", "--epochs", "1", "--run-dir", "runs/r", "--in-process", "--no-bag",
                      "--no-tensorboard", *TINY, cwd=cwd)
    assert res.rc == 0, res.out
    return cwd / "runs" / "r"


def _hashes(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


def _resolve(run_dir: Path, damaged: str) -> str:
    """resolve_plan on a --resume of run_dir: 'ok' or 'refused'; asserts nothing else on disk changed."""
    from gargaml_learner.cli import build_parser
    from gargaml_learner.ros.train_plan import TrainError, resolve_plan
    before = {k: v for k, v in _hashes(run_dir).items() if k != damaged}
    args = build_parser(only="train").parse_args(["train", "--resume", str(run_dir), "--in-process",
                                                  "--no-progress"])
    try:
        resolve_plan(args)
        outcome = "ok"
    except TrainError as e:
        assert str(e) and "\n" not in str(e), str(e)  # one clear line
        outcome = "refused"
    after = {k: v for k, v in _hashes(run_dir).items() if k != damaged}
    assert after == before
    return outcome


@pytest.fixture
def fresh_copy(tiny_run, tmp_path):
    def make() -> Path:
        dst = tmp_path / f"copy{len(list(tmp_path.iterdir()))}"
        shutil.copytree(tiny_run, dst)
        return dst
    return make


CONFIG_KEYS = None


def _config_keys():
    from gargaml_learner.core.config import Config
    return sorted(Config.valid_keys())


@FUZZ
@given(edits=st.lists(st.tuples(st.sampled_from(_config_keys() + ["not_a_key"]), st.one_of(st.just("<del>"), ANY_VALUE)),
                      min_size=1, max_size=3))
def test_fuzz_config_yaml(fresh_copy, edits):
    run = fresh_copy()
    cfg = yaml.safe_load((run / "config.yaml").read_text())
    for key, value in edits:
        if value == "<del>":
            cfg.pop(key, None)
        else:
            cfg[key] = value
    (run / "config.yaml").write_text(yaml.safe_dump(cfg))
    _resolve(run, "config.yaml")


@FUZZ
@given(data=st.one_of(st.binary(max_size=200), st.text(max_size=200).map(str.encode)))
def test_fuzz_config_and_run_file_bytes(fresh_copy, data):
    run = fresh_copy()
    for name in ("config.yaml", "run.yaml"):
        original = (run / name).read_bytes()
        (run / name).write_bytes(data)
        _resolve(run, name)
        (run / name).write_bytes(original)


@FUZZ
@given(edits=st.lists(st.tuples(st.sampled_from(["run_id", "bag_dir", "namespaces", "num_sims", "attached",
                                                 "from_bag", "ros", "other"]), st.one_of(st.just("<del>"), ANY_VALUE)),
                      min_size=1, max_size=3))
def test_fuzz_run_yaml(fresh_copy, edits):
    run = fresh_copy()
    info = yaml.safe_load((run / "run.yaml").read_text())
    for key, value in edits:
        if value == "<del>":
            info.pop(key, None)
        else:
            info[key] = value
    (run / "run.yaml").write_text(yaml.safe_dump(info))
    _resolve(run, "run.yaml")


def _paths(tree, prefix=()):
    """Every key path of a nested dict (the checkpoint's structure)."""
    out = []
    if isinstance(tree, dict):
        for k, v in tree.items():
            out.append(prefix + (k,))
            out += _paths(v, prefix + (k,))
    return out


@pytest.fixture(scope="module")
def checkpoint_paths(tiny_run):
    import torch
    state = torch.load(tiny_run / "checkpoints" / "last.pt", map_location="cpu", weights_only=True)
    return [p for p in _paths(state) if p[0] not in ("format", "version")]


CHECKPOINT_VALUES = st.one_of(st.just("<del>"), st.none(), st.integers(-3, 2 ** 40), st.text(max_size=5),
                              st.just({}), st.just([]), st.sampled_from(["<tensor-1>", "<tensor-3x3>"]))


@FUZZ
@given(data=st.data())
def test_fuzz_checkpoint_structure(fresh_copy, checkpoint_paths, data):
    import torch
    run = fresh_copy()
    path = run / "checkpoints" / "last.pt"
    state = torch.load(path, map_location="cpu", weights_only=True)
    for _ in range(data.draw(st.integers(1, 3))):
        keys = data.draw(st.sampled_from(checkpoint_paths))
        value = data.draw(CHECKPOINT_VALUES)
        node = state
        for k in keys[:-1]:
            if not isinstance(node, dict) or k not in node:
                break
            node = node[k]
        else:
            if isinstance(node, dict):
                if value == "<del>":
                    node.pop(keys[-1], None)
                else:
                    node[keys[-1]] = {"<tensor-1>": torch.zeros(1), "<tensor-3x3>": torch.ones(3, 3)}.get(value, value) \
                        if isinstance(value, str) else value
    torch.save(state, path)
    _resolve(run, "checkpoints/last.pt")
