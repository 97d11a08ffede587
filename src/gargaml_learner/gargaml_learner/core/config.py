"""Every hyper-parameter in one dataclass; YAML presets; ``key=value`` overrides.

    cfg = load_config("fast", ["epochs=5", "tau=0.05", "train_tasks=[FetchReach, FetchPush]"])

Presets live in ``core/presets/<name>.yaml`` (package data); a path to a YAML
file works too. Override values are parsed with YAML typing (``1e-3`` -> float,
``[a, b]`` -> list, ``null`` -> None, ``true`` -> bool). Unknown keys raise
:class:`ConfigError` listing the valid ones.
"""
from __future__ import annotations

import dataclasses
import difflib
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

import yaml

from ..safe_yaml import YamlError, load_yaml_text, read_yaml_file, short

PRESET_DIR = Path(__file__).resolve().parent / "presets"
ALGORITHMS = ("sac_her", "mtl", "gargaml")
MULTITASK_ALGORITHMS = ("mtl", "gargaml")  # train on `train_tasks` (one or several); sac_her on its one `task`
SAC_UPDATES = ("autograd", "manual", "compiled")  # how SAC.update computes its gradients (sac.py, sac_manual.py)
# the goal rewards the environments give (``compute_reward``): the names of the simulator's
# fetch_sim_node.sim.reward.REWARD_TYPES, kept here so that the core imports no simulator
# (test_imports checks that the two agree)
REWARD_TYPES = ("binary", "negative")
PRECISIONS = ("float32", "bfloat16", "auto")  # auto: bfloat16 where the CPU has native bf16 matmuls (sac.py)
# keys of earlier versions: rejected with the reason (a silently ignored key would hide that a
# saved config no longer means what it says)
# upper bounds of values that are accepted and then hang or exhaust memory: k_her relabels with a
# probability k/(1+k) (16: 94 %, beyond that only the cost grows); torch_threads beyond any
# CPU's cores only adds threads (`gargaml train` also refuses more than this machine's cores)
MAX_K_HER = 16
MAX_TORCH_THREADS = 256
REMOVED_KEYS = {
    "vmap_tasks": "GARGAML's per-task critic loops are always vmapped (a python loop over the tasks "
                  "measured the same speed, so the switch went)",
}


class ConfigError(ValueError):
    """Bad preset name, unknown key or invalid value."""


@dataclass
class Config:
    """All hyper-parameters of a run (defaults = paper appendix B, SAC+HER)."""

    # --- algorithm and tasks ---
    algorithm: str = "sac_her"            # sac_her | mtl | gargaml
    task: str = "FetchReach"              # sac_her task (also the fine-tuning task)
    train_tasks: list = field(default_factory=lambda: ["FetchReach", "FetchPush", "FetchPickAndPlace"])
    train_goal_split: str = "all"         # goal split for training episodes
    eval_task: str | None = None          # None: `task` (sac_her) / first train task (mtl, gargaml)
    eval_goal_split: str = "test"         # paper protocol: evaluate on the test zone D
    eval_tasks: list | None = None        # also evaluated each epoch (metrics column test_success_<task>)
    reward_type: str = "binary"           # binary (0/1, paper) | negative (-1/0)
    # --- schedule (paper: epochs of 2 cycles; episodes, then gradient updates) ---
    epochs: int = 200
    cycles: int = 2
    episodes_per_epoch: int = 50          # split evenly over cycles
    gradient_updates: int = 40            # per cycle (sac_her 40, mtl 20)
    num_envs: int = 1                     # parallel env instances (episodes collected N at a time)
    max_episode_steps: int = 50
    eval_episodes: int = 10
    # --- SAC ---
    hidden_sizes: list = field(default_factory=lambda: [256, 256])
    actor_lr: float = 1e-3
    critic_lr: float = 1e-3
    alpha_lr: float = 1e-3
    gamma: float = 0.98
    tau: float = 0.001
    batch_size: int = 256
    buffer_size: int = 1_000_000          # transitions (per buffer)
    init_alpha: float = 1.0
    learn_alpha: bool = True
    target_entropy: float | None = None   # None: -|A|
    clip_return: bool = True              # clip TD targets to the reachable return range (not in paper)
    log_std_min: float = -5.0
    log_std_max: float = 2.0
    # --- HER ---
    her: bool = True
    k_her: int = 4                        # 'future' strategy, relabel prob 1 - 1/(1+k); at most MAX_K_HER
    n_step: int = 1                       # n-step returns from the buffer (1: the paper's one-step TD);
                                          # at most max_episode_steps
    random_eps: float = 0.0               # training episodes: prob. of a uniform random action (HER baselines 0.3)
    scripted_envs: int = 0                # training episodes (every algorithm's; GARGAML's pre-adaptation R_i ones,
                                          # never its post-adaptation ones): the first k env instances act with the
                                          # task's scripted controller (demonstrations in the replay; 0: none)
    # --- observation/goal normaliser (HER baselines; not in the paper) ---
    normalize: bool = True
    norm_clip: float = 5.0
    norm_eps: float = 0.01
    clip_obs: float = 200.0
    # --- GARGAML ---
    inner_updates: int = 10               # inner SGD steps of the task-specific copies
    meta_iterations: int | None = None    # meta-iterations per cycle (paper: 1; None: gradient_updates // inner_updates)
    inner_critic_lr: float = 1e-3         # inner step size of the critic copies (plain SGD, differentiable)
    inner_actor_lr: float = 1e-3          # inner Adam step size of the actor copies
    meta_lr: float = 5e-3                 # Adam step size of the meta-update of the critics' initial params
    meta_batch_size: int = 128
    meta_batch_source: str = "meta"       # meta: R_meta_i (Algorithm 1) | task_and_meta: half R_i, half R_meta_i
    meta_tasks: int | None = None         # tasks sampled per cycle (None: all train tasks)
    meta_episodes: int | None = None      # post-adaptation episodes per task per cycle (None: num_envs)
    second_order: bool = False            # differentiate through the inner steps (else first-order MAML)
    meta_grad_clip: float = 10.0          # max global norm of the meta-gradient
    inner_grad_clip: float | None = None  # max global norm of each inner critic SGD step's gradient (None: plain)
    # --- run / bookkeeping ---
    seed: int = 123
    init_checkpoint: str | None = None    # fine-tuning: start from this checkpoint's networks (None: scratch)
    checkpoint_every: int = 1             # epochs between checkpoints (0: only at the end)
    checkpoint_buffer: bool = True        # include replay buffers in checkpoints (exact resume)
    torch_threads: int = 1                # at most MAX_TORCH_THREADS
    device: str = "cpu"
    precision: str = "float32"            # float32 | bfloat16 (mixed: bf16 hidden-layer matmuls in SAC updates)
                                          # | auto (bfloat16 on AMX / AVX512-BF16 CPUs, else float32)
    sac_update: str = "autograd"          # autograd | manual | compiled (hand-derived backward, core/sac_manual.py)
    progress: bool = True                 # tqdm bar

    # ----------------------------------------------------------------------------------
    def validate(self) -> "Config":
        if self.algorithm not in ALGORITHMS:
            raise ConfigError(f"unknown algorithm {short(self.algorithm)}; valid: {', '.join(ALGORITHMS)}")
        if self.cycles < 1 or self.episodes_per_epoch < self.cycles:
            raise ConfigError("need cycles >= 1 and episodes_per_epoch >= cycles")
        if self.algorithm in MULTITASK_ALGORITHMS and not self.train_tasks:
            raise ConfigError(f"{self.algorithm} needs a non-empty train_tasks list")
        if self.precision not in PRECISIONS:
            raise ConfigError(f"precision must be one of {', '.join(PRECISIONS)}, got {short(self.precision)}")
        if self.meta_batch_source not in ("meta", "task_and_meta"):
            raise ConfigError(f"meta_batch_source must be 'meta' or 'task_and_meta', got {short(self.meta_batch_source)}")
        if self.sac_update not in SAC_UPDATES:
            raise ConfigError(f"sac_update must be one of {', '.join(SAC_UPDATES)}, got {short(self.sac_update)}")
        if self.reward_type not in REWARD_TYPES:
            raise ConfigError(f"reward_type must be one of {', '.join(REWARD_TYPES)}, "
                              f"got {short(self.reward_type)}")
        if self.scripted_envs:
            self._validate_scripted_envs()
        if self.device != "cpu":
            raise ConfigError(f"device {short(self.device)} is not supported: the core runs on the CPU (device: cpu)")
        self._validate_numbers()
        return self

    def _validate_scripted_envs(self) -> None:
        k = self.scripted_envs
        if isinstance(k, bool) or not isinstance(k, int) or not 0 <= k < self.num_envs:
            raise ConfigError(f"scripted_envs must be an integer in [0, num_envs - 1 = {self.num_envs - 1}] "
                              f"(some instances must run the policy), got {short(k)}")

    def _validate_numbers(self) -> None:
        """Ranges of every numeric value, checked before anything is started or written."""
        def bad(key: str, rule: str) -> ConfigError:
            return ConfigError(f"{key} must be {rule}, got {short(getattr(self, key))}")

        floats = ("actor_lr", "critic_lr", "alpha_lr", "gamma", "tau", "init_alpha", "log_std_min",
                  "log_std_max", "norm_clip", "norm_eps", "clip_obs", "inner_critic_lr", "inner_actor_lr",
                  "meta_lr", "meta_grad_clip", "random_eps")
        optional = tuple(k for k in ("target_entropy", "inner_grad_clip") if getattr(self, k) is not None)
        for key in floats + optional:
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise bad(key, "a finite number")
        for key in ("actor_lr", "critic_lr", "alpha_lr", "init_alpha", "norm_clip", "norm_eps", "clip_obs",
                    "inner_actor_lr", "meta_lr", "meta_grad_clip"):
            if getattr(self, key) <= 0:
                raise bad(key, "> 0")
        if self.inner_critic_lr < 0:  # 0: no inner critic step (the meta-step ablation: theta_i = theta)
            raise bad("inner_critic_lr", ">= 0")
        if self.inner_grad_clip is not None and self.inner_grad_clip <= 0:
            raise bad("inner_grad_clip", "> 0 or null")
        if not 0.0 < self.gamma < 1.0:
            raise bad("gamma", "in (0, 1)")
        if not 0.0 < self.tau <= 1.0:
            raise bad("tau", "in (0, 1]")
        if not 0.0 <= self.random_eps <= 1.0:
            raise bad("random_eps", "in [0, 1]")
        if self.log_std_min >= self.log_std_max:
            raise bad("log_std_min", f"< log_std_max ({self.log_std_max})")
        minimum = {"epochs": 1, "num_envs": 1, "batch_size": 1, "max_episode_steps": 1, "eval_episodes": 0,
                   "inner_updates": 1, "meta_batch_size": 1, "n_step": 1, "gradient_updates": 0, "k_her": 0,
                   "torch_threads": 1, "checkpoint_every": 0, "episodes_per_epoch": 1}
        for key, low in minimum.items():
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise bad(key, f"an integer >= {low}")
        upper = {"n_step": (self.max_episode_steps, "max_episode_steps = "), "k_her": (MAX_K_HER, ""),
                 "torch_threads": (MAX_TORCH_THREADS, "")}
        for key, (high, label) in upper.items():
            if getattr(self, key) > high:
                raise bad(key, f"an integer in [{minimum[key]}, {label}{high}]")
        for key in ("meta_iterations", "meta_tasks", "meta_episodes"):
            value = getattr(self, key)
            if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
                raise bad(key, "an integer >= 1 or null")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or not 0 <= self.seed < 2 ** 32:
            raise bad("seed", "an integer in [0, 2**32 - 1]")
        if not isinstance(self.buffer_size, int) or self.buffer_size < self.max_episode_steps:
            raise bad("buffer_size", f"an integer >= max_episode_steps ({self.max_episode_steps})")
        if not self.hidden_sizes or not all(isinstance(h, int) and not isinstance(h, bool) and h >= 1
                                            for h in self.hidden_sizes):
            raise bad("hidden_sizes", "a non-empty list of positive integers")
        for key in ("train_tasks", "eval_tasks"):
            value = getattr(self, key)
            if value is not None and not all(isinstance(t, str) for t in value):
                raise bad(key, "a list of task names")

    @property
    def meta_iterations_per_cycle(self) -> int:
        """GARGAML rounds per cycle; by default as many inner actor steps as SAC+HER's updates."""
        if self.meta_iterations is not None:
            return int(self.meta_iterations)
        return max(1, self.gradient_updates // self.inner_updates)

    @property
    def episodes_per_cycle(self) -> int:
        return max(1, self.episodes_per_epoch // self.cycles)

    @property
    def env_steps_per_epoch(self) -> int:
        """Training env steps an epoch collects (evaluation excluded): each collection runs whole
        batches of ``num_envs`` episodes; GARGAML collects every sampled task, each also with its
        post-adaptation episodes. What the arms of a comparison must match over a run."""
        def batches(n: int) -> int:
            return math.ceil(n / self.num_envs) * self.num_envs
        per_cycle = batches(self.episodes_per_cycle)
        if self.algorithm == "gargaml":
            n_tasks = len(self.train_tasks) if self.meta_tasks is None else min(self.meta_tasks, len(self.train_tasks))
            per_cycle = n_tasks * (per_cycle + batches(self.meta_episodes or self.num_envs))
        return self.cycles * per_cycle * self.max_episode_steps

    @property
    def tasks(self) -> list[str]:
        """Tasks this run collects data on."""
        return training_tasks(self.algorithm, self.task, self.train_tasks)

    @property
    def evaluation_task(self) -> str:
        return self.eval_task or self.tasks[0]

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def save(self, path: str | os.PathLike) -> None:
        with open(path, "w") as f:
            yaml.safe_dump(self.to_dict(), f, sort_keys=False)

    @classmethod
    def valid_keys(cls) -> list[str]:
        return [f.name for f in dataclasses.fields(cls)]

    @classmethod
    def check_keys(cls, keys: Iterable[str]) -> None:
        """ConfigError naming any key that is not a field (a removed one with why it went)."""
        keys = list(keys)
        removed = [k for k in keys if k in REMOVED_KEYS]
        if removed:
            raise ConfigError("; ".join(f"config key {short(k)} was removed: {REMOVED_KEYS[k]}" for k in removed)
                              + " (delete it from the preset, run config or --set)")
        valid = cls.valid_keys()
        unknown = sorted(set(keys) - set(valid))
        if unknown:
            guesses = {k: difflib.get_close_matches(str(k), valid, n=1) for k in unknown[:10]}
            named = ", ".join(short(k) + (f" (did you mean {g[0]}?)" if g else "") for k, g in guesses.items())
            # with a guess for every key the list of all valid keys only buries it
            rest = "" if all(guesses.values()) else f"; valid keys: {', '.join(valid)}"
            raise ConfigError(f"unknown config key{'s' if len(unknown) > 1 else ''} {named}{rest}")

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> "Config":
        cls.check_keys(values)
        return cls(**values).validate()


def training_tasks(algorithm: str, task: str, train_tasks) -> list:
    """The tasks a run of `algorithm` trains on: mtl / gargaml their `train_tasks`, sac_her its `task`.
    The one place that says which of the config's task fields an algorithm reads."""
    return list(train_tasks) if algorithm in MULTITASK_ALGORITHMS else [task]


def resolved_algorithm(preset: str | None, overrides: Iterable[str] = (), algorithm: str | None = None) -> str:
    """The algorithm `load_config(preset, overrides, algorithm=...)` will run, by the same precedence
    (keyword, then ``--set``, then the preset), without resolving the rest of the config."""
    if algorithm is not None:
        return algorithm
    user = parse_overrides(overrides)
    if "algorithm" in user:
        return user["algorithm"]
    return (load_preset(preset) if preset else {}).get("algorithm", Config.algorithm)


def available_presets() -> list[str]:
    return sorted(p.stem for p in PRESET_DIR.glob("*.yaml"))


def load_preset(name_or_path: str) -> dict[str, Any]:
    """Values of a preset name (``fast``) or a YAML file path."""
    path = Path(name_or_path)
    if not path.suffix:
        path = PRESET_DIR / f"{name_or_path}.yaml"
    if not path.is_file():
        raise ConfigError(f"no preset {short(name_or_path)}; available: {', '.join(available_presets())}")
    values = read_yaml_mapping(path, "preset")
    if values is None:
        values = {}
    values.pop("base", None)
    return values


def read_yaml_mapping(path: Path, what: str) -> dict[str, Any] | None:
    """A YAML file's mapping (None when the file is empty); damaged, aliased or oversized
    files (safe_yaml's limits) raise ConfigError."""
    try:
        values = read_yaml_file(path)
    except YamlError as e:
        raise ConfigError(f"{what} {path} {e}") from None
    except OSError as e:
        raise ConfigError(f"cannot read {what} {path}: {e.strerror}") from None
    if values is not None and not isinstance(values, dict):
        raise ConfigError(f"{what} {path} is not a mapping of config keys (got {type(values).__name__})")
    return values


def parse_overrides(overrides: Iterable[str]) -> dict[str, Any]:
    """['a=1', 'b=[x, y]'] -> {'a': 1, 'b': ['x', 'y']} (values parsed as YAML, safe_yaml's limits)."""
    out: dict[str, Any] = {}
    for item in overrides:
        if "=" not in item:
            raise ConfigError(f"override {short(item)} is not key=value")
        key, _, raw = item.partition("=")
        key = key.strip()
        Config.check_keys([key])
        try:
            out[key] = load_yaml_text(raw) if raw.strip() != "" else None
        except YamlError as e:
            raise ConfigError(f"cannot parse the value of {key!r}: {short(raw)} {e}") from None
    return out


def _coerce(values: dict[str, Any]) -> dict[str, Any]:
    """Light type coercion by the dataclass annotations (ints given to float fields etc.)."""
    types = {f.name: f.type for f in dataclasses.fields(Config)}
    out = dict(values)
    for k, v in values.items():
        t = str(types.get(k, ""))
        if v is None:
            if "None" not in t:
                raise ConfigError(f"{k} cannot be null")
            continue
        try:
            if t.startswith("float"):
                out[k] = float(v)
            elif t.startswith("int"):
                if isinstance(v, bool) or float(v) != int(v):
                    raise ValueError
                out[k] = int(v)
            elif t.startswith("bool"):
                if not isinstance(v, bool):
                    raise ValueError
            elif t.startswith("str"):
                if isinstance(v, (list, dict)):
                    raise ValueError
                out[k] = str(v)
            elif t.startswith("list") and not isinstance(v, list):
                out[k] = [v]
        except (TypeError, ValueError):
            raise ConfigError(f"{k}: expected {t}, got {short(v)}") from None
    return out


def load_config(preset: str | None = "paper_sac_her", overrides: Iterable[str] = (),
                **kwargs: Any) -> Config:
    """Config from a preset (name or YAML path, None = dataclass defaults), then
    ``key=value`` overrides (strings), then keyword overrides."""
    values = load_preset(preset) if preset else {}
    user = parse_overrides(overrides)
    Config.check_keys(kwargs)
    user.update(kwargs)
    values = resolve_sections(values, user)
    values.update(user)
    Config.check_keys(values)  # before the coercion, which would misreport an unknown key set to null
    return Config.from_dict(_coerce(values))


def resolve_sections(values: dict[str, Any], user: dict[str, Any]) -> dict[str, Any]:
    """Flatten a preset's ``per_algorithm`` / ``per_task`` sections for the run at hand.

    Order (later wins): the preset's top level, ``per_algorithm[<algorithm>]``,
    ``per_task[<task>]`` (sac_her's task, or the single train task of mtl/gargaml) or
    ``per_task["multitask"]`` (mtl/gargaml on several tasks), then that task section's own
    ``per_algorithm[<algorithm>]``, then the user's values.
    """
    values = dict(values)
    per_algorithm = values.pop("per_algorithm", None) or {}
    per_task = values.pop("per_task", None) or {}
    for name, section in (("per_algorithm", per_algorithm), ("per_task", per_task)):
        if not isinstance(section, dict) or not all(isinstance(v, dict) for v in section.values()):
            raise ConfigError(f"preset section {short(name)} must map names to mappings of config values")
    merged = {**values, **user}
    algorithm = merged.get("algorithm", Config.algorithm)
    values.update(per_algorithm.get(algorithm, {}))
    merged = {**values, **user}
    train_tasks = merged.get("train_tasks") or Config().train_tasks
    train_tasks = [train_tasks] if isinstance(train_tasks, str) else train_tasks
    tasks = training_tasks(algorithm, merged.get("task", Config.task), train_tasks)
    key = str(tasks[0]) if len(tasks) == 1 else "multitask"
    task_values = dict(per_task.get(key, {}))
    nested = task_values.pop("per_algorithm", None) or {}  # e.g. multitask epochs per algorithm
    if not isinstance(nested, dict) or not all(isinstance(v, dict) for v in nested.values()):
        raise ConfigError(f"preset section per_task.{key}.per_algorithm must map names to mappings")
    values.update(task_values)
    values.update(nested.get(algorithm, {}))
    return values


def load_run_config(run_dir: str | os.PathLike) -> Config:
    """The effective config saved in a run directory (``config.yaml``).

    Unlike a preset, an empty or damaged config.yaml is an error: falling back to the
    defaults would continue a different run than the one that was checkpointed."""
    path = Path(run_dir) / "config.yaml"
    if not path.is_file():
        raise ConfigError(f"{path}: no such file (not a run directory)")
    if not read_yaml_mapping(path, "run config"):
        raise ConfigError(f"run config {path} is empty (damaged run directory)")
    return load_config(str(path))
