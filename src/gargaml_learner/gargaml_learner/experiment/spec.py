"""What a sweep runs: one RunSpec per `gargaml train` process, for the paper's two experiments.

Experiment 1 (`goals`, paper sections 5.2 / 6.1, Figure 2): sac_her and gargaml
on each task, trained on zones A-C (`train`), evaluated on zone D (`test`).

Experiment 2 (`tasks`, sections 5.3 / 6.2, Figure 3): gargaml and mtl
(pre-)trained on the training tasks, then sac_her fine-tuned on the held-out
task (and on each training task) from (a) the GARGAML initialisation, (b) the
MTL one, (c) scratch. Fine-tuning run `s` starts from pre-training run `s`.

A RunSpec knows its labels (figure, panel, method: what the statistics and the
plots group by), its `gargaml train` arguments, the run it starts from, and its
planned epoch count, resolved through the preset exactly as `gargaml train`
resolves it (per-algorithm / per-task sections included).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

TRAIN_TASKS = ("FetchReach", "FetchPush", "FetchPickAndPlace")
HELD_OUT_TASK = "FetchSlide"
# the sweeps' default seeds: the presets were tuned by watching seeds 1-5 (docs/results.md, "Protocol")
FRESH_SEEDS = (101, 102, 103, 104, 105)
METHOD_LABELS = {"sac_her": "SAC+HER", "gargaml": "GARGAML", "mtl": "SAC+HER MTL", "scratch": "scratch"}


def short(task: str) -> str:
    return task.removeprefix("Fetch")


@dataclass
class Curve:
    """One success-rate curve a run contributes: metrics.csv `column` under (figure, panel, method)."""

    figure: str
    panel: str       # a task name
    method: str
    column: str = "test_success"


@dataclass
class RunSpec:
    name: str                       # unique in the sweep; run directory and results folder name
    algo: str
    seed: int
    task: str | None = None         # sac_her's task
    tasks: list | None = None       # mtl / gargaml training tasks
    eval_task: str | None = None
    train_split: str | None = None
    eval_split: str | None = None
    init_from: str | None = None    # fine-tuning: the run whose checkpoints/last.pt is the init
    epochs: int | None = None       # --epochs given to the sweep (None: the preset's)
    preset: str = "budget"
    sets: list = field(default_factory=list)   # --set KEY=VALUE passthrough
    curves: list = field(default_factory=list)  # [Curve]
    role: str = "train"             # train | pretrain | finetune
    planned_epochs: int = 0         # resolved from preset + flags (filled by resolve())

    # ------------------------------------------------------------------ identity
    def identity(self) -> dict:
        """What makes two runs the same run (a rerun must not change it); epochs may grow."""
        return {k: v for k, v in asdict(self).items() if k not in ("epochs", "planned_epochs", "curves")}

    def train_args(self) -> list[str]:
        """`gargaml train` arguments, without directories and the init checkpoint path."""
        args = ["--algo", self.algo, "--preset", self.preset, "--seed", str(self.seed)]
        if self.task:
            args += ["--task", self.task]
        if self.tasks:
            args += ["--tasks", *self.tasks]
        for flag, value in (("--eval-task", self.eval_task), ("--train-split", self.train_split),
                            ("--eval-split", self.eval_split), ("--epochs", self.epochs)):
            if value is not None:
                args += [flag, str(value)]
        for item in self.sets:
            args += ["--set", item]
        return args

    def config_kwargs(self) -> dict:
        """The keyword overrides `gargaml train` derives from these flags (train_plan.build_config)."""
        kw = {"algorithm": self.algo, "seed": self.seed}
        for key, value in (("task", self.task), ("train_tasks", self.tasks), ("eval_task", self.eval_task),
                           ("train_goal_split", self.train_split), ("eval_goal_split", self.eval_split),
                           ("epochs", self.epochs)):
            if value is not None:
                kw[key] = value
        return kw

    def config(self) -> dict:
        """The fully resolved config `gargaml train` gets from these flags (core.Config as a dict;
        init_checkpoint is left out: the runner adds its path); ConfigError on bad input."""
        from ..core.config import load_config
        return load_config(self.preset, self.sets, **self.config_kwargs()).to_dict()

    def resolve(self) -> "RunSpec":
        """Fill planned_epochs (and eval-task curves) from the preset; ConfigError on bad input."""
        from ..core.config import load_config
        cfg = load_config(self.preset, self.sets, **self.config_kwargs())
        self.planned_epochs = int(cfg.epochs)
        if self.role == "pretrain":
            # one curve per evaluated training task: test_success_<task> columns (cfg.eval_tasks),
            # else the evaluation task's test_success
            extra = [t for t in (cfg.eval_tasks or ())]
            method = self.curves[0].method if self.curves else self.algo
            if extra:
                self.curves = [Curve("fig3_pretrain", t, method, f"test_success_{t}") for t in extra]
            else:
                self.curves = [Curve("fig3_pretrain", cfg.evaluation_task, method)]
        return self

    def to_dict(self) -> dict:
        d = asdict(self)
        d["curves"] = [asdict(c) if isinstance(c, Curve) else dict(c) for c in self.curves]
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "RunSpec":
        d = dict(d)
        d["curves"] = [Curve(**c) for c in d.get("curves", [])]
        return cls(**d)


# ---------------------------------------------------------------------------- experiment 1
def goals_runs(tasks, algos, seeds, preset="budget", epochs=None, sets=(), train_split="train",
               eval_split="test") -> list[RunSpec]:
    """Experiment 1: each algorithm on each task alone, train zones A-C, evaluate zone D."""
    runs = []
    for task in tasks:
        for seed in seeds:
            for algo in algos:
                spec = RunSpec(name=f"{algo}-{short(task)}-s{seed}", algo=algo, seed=seed, preset=preset,
                               epochs=epochs, sets=list(sets), train_split=train_split, eval_split=eval_split,
                               curves=[Curve("fig2", task, algo)])
                if algo == "sac_her":
                    spec.task = task
                else:       # gargaml / mtl on one task: its only training task, evaluated on it
                    spec.tasks, spec.eval_task = [task], task
                runs.append(spec)
    return runs


# ---------------------------------------------------------------------------- experiment 2
INITS = ("gargaml", "mtl", "scratch")


def tasks_runs(train_tasks, test_task, finetune_tasks, inits, seeds, preset="budget", epochs=None,
               pretrain_epochs=None, finetune_epochs=None, sets=(), pretrain_sets=(), finetune_sets=(),
               train_split="train", eval_split="test") -> list[RunSpec]:
    """Experiment 2: pre-train gargaml / mtl on train_tasks, fine-tune sac_her on each of
    finetune_tasks (the held-out test_task first) from each init (or scratch).
    ``pretrain_epochs``: one count for both, or {algo: epochs}."""
    runs: list[RunSpec] = []
    for seed in seeds:
        for init in inits:
            if init == "scratch":
                continue
            runs.append(RunSpec(
                name=f"pretrain-{init}-s{seed}", algo=init, seed=seed, tasks=list(train_tasks),
                train_split=train_split, eval_split=eval_split, preset=preset,
                epochs=_for_algo(pretrain_epochs, init, default=epochs),
                sets=[*sets, *pretrain_sets], role="pretrain", curves=[Curve("fig3_pretrain", "", init)]))
    for task in dict.fromkeys([test_task, *finetune_tasks]):
        for seed in seeds:
            for init in inits:
                tag = "scratch" if init == "scratch" else f"from-{init}"
                runs.append(RunSpec(
                    name=f"finetune-{short(task)}-{tag}-s{seed}", algo="sac_her", seed=seed, task=task,
                    train_split=train_split, eval_split=eval_split, preset=preset,
                    epochs=finetune_epochs if finetune_epochs is not None else epochs,
                    sets=[*sets, *finetune_sets], role="finetune",
                    init_from=None if init == "scratch" else f"pretrain-{init}-s{seed}",
                    curves=[Curve("fig3", task, init)]))
    return runs


def _for_algo(value, algo: str, default=None):
    """A per-algorithm setting: one value for all, or {algo: value} (missing: default)."""
    if isinstance(value, dict):
        return value.get(algo, default)
    return default if value is None else value


def method_label(method: str) -> str:
    return METHOD_LABELS.get(method, method)


# the figures a sweep's curves go to (Curve.figure), with their titles
FIGURES = {
    "fig2": "Figure 2 (experiment 1): one task, many goals; test-zone (D) success during training",
    "fig3": "Figure 3 (experiment 2): SAC+HER fine-tuning from each initialisation; test-zone (D) success",
    "fig3_pretrain": "Experiment 2 pre-training (GARGAML meta-training, SAC+HER MTL): each training task's "
                     "test-zone success",
}


def figure_method_label(figure: str, method: str) -> str:
    if figure == "fig3":
        return "scratch" if method == "scratch" else f"from {method_label(method)}"
    return method_label(method)
