"""Config presets, key=value overrides with YAML typing, unknown keys."""
from __future__ import annotations

import pytest
import yaml
from hypothesis import HealthCheck, given, settings, strategies as st

from gargaml_learner.core.config import Config, ConfigError, available_presets, load_config, parse_overrides
from yaml_bomb import alias_bomb


def test_presets_carry_paper_values():
    assert {"paper_sac_her", "paper_mtl", "paper_gargaml", "fast"} <= set(available_presets())
    s, m, g = (load_config(p) for p in ("paper_sac_her", "paper_mtl", "paper_gargaml"))
    for c in (s, m, g):
        assert (c.actor_lr, c.critic_lr, c.alpha_lr) == (1e-3, 1e-3, 1e-3)
        assert (c.gamma, c.tau, c.buffer_size, c.batch_size, c.seed) == (0.98, 0.001, 1_000_000, 256, 123)
        assert (c.epochs, c.episodes_per_epoch, c.max_episode_steps, c.k_her, c.cycles) == (200, 50, 50, 4, 2)
        assert c.her
    assert (s.algorithm, s.gradient_updates) == ("sac_her", 40)
    assert (m.algorithm, m.gradient_updates) == ("mtl", 20)
    assert (g.algorithm, g.inner_updates, g.meta_lr, g.meta_batch_size) == ("gargaml", 10, 5e-3, 128)
    assert m.train_tasks == ["FetchReach", "FetchPush", "FetchPickAndPlace"] and m.eval_task == "FetchSlide"


def test_overrides_are_yaml_typed():
    c = load_config("fast", ["epochs=3", "tau=5e-2", "her=false", "eval_task=null",
                             "train_tasks=[FetchPush, FetchSlide]", "hidden_sizes=[64, 64]", "meta_lr=1"])
    assert c.epochs == 3 and c.tau == 0.05 and c.her is False and c.eval_task is None
    assert c.train_tasks == ["FetchPush", "FetchSlide"] and c.hidden_sizes == [64, 64]
    assert isinstance(c.meta_lr, float) and c.meta_lr == 1.0
    assert parse_overrides(["task=FetchPush"]) == {"task": "FetchPush"}


def test_unknown_keys_and_bad_values_are_clear_errors():
    with pytest.raises(ConfigError, match="unknown config key 'nope'.*valid keys:.*batch_size"):
        load_config("fast", ["nope=1"])
    with pytest.raises(ConfigError, match="not key=value"):
        load_config("fast", ["epochs"])
    with pytest.raises(ConfigError, match="epochs: expected int"):
        load_config("fast", ["epochs=abc"])
    with pytest.raises(ConfigError, match="unknown algorithm"):
        load_config("fast", ["algorithm=ppo"])
    with pytest.raises(ConfigError, match="no preset 'missing'.*fast"):
        load_config("missing")
    with pytest.raises(ConfigError, match="unknown config key"):
        Config.from_dict({"gama": 0.9})


def test_a_misspelt_key_gets_the_key_it_resembles():
    with pytest.raises(ConfigError) as e:
        load_config("fast", ["tua=0.05"])
    assert "'tua' (did you mean tau?)" in str(e.value) and "valid keys" not in str(e.value)
    with pytest.raises(ConfigError) as e:  # one key with no look-alike: the full list again
        Config.from_dict({"gama": 0.9, "zzzz": 1})
    assert "'gama' (did you mean gamma?)" in str(e.value) and "valid keys: " in str(e.value)


def test_saved_config_round_trips(tmp_path):
    c = load_config("paper_gargaml", ["second_order=true", "epochs=7"])
    c.save(tmp_path / "config.yaml")
    assert load_config(str(tmp_path / "config.yaml")) == c


def test_budget_preset_resolves_per_algorithm_and_per_task_values():
    """`--preset budget` holds per-task schedules: the run's task picks them, flags win."""
    reach = load_config("budget", [], algorithm="sac_her", task="FetchReach")
    push = load_config("budget", [], algorithm="sac_her", task="FetchPush")
    assert (reach.epochs, reach.batch_size, reach.n_step, reach.reward_type) == (10, 256, 3, "negative")
    assert (push.epochs, push.batch_size, push.n_step, push.reward_type) == (130, 512, 3, "negative")
    assert (push.sac_update, reach.sac_update) == ("compiled", "autograd")
    assert push.train_goal_split == "train" and push.eval_goal_split == "test"
    # gargaml on one task: the task's schedule plus gargaml's values: SAC+HER's critic step per
    # meta-step, twice its updates per cycle (a cycle holds twice its env steps)
    g = load_config("budget", [], algorithm="gargaml", train_tasks=["FetchPush"])
    assert (g.epochs, g.inner_updates, g.meta_lr) == (65, 1, push.critic_lr)  # 260k env steps, as SAC+HER's 130
    assert (g.meta_batch_size, g.meta_batch_source, g.inner_grad_clip) == (push.batch_size, "task_and_meta", 10.0)
    assert g.meta_iterations_per_cycle == 2 * push.gradient_updates
    multi = load_config("budget", [], algorithm="mtl", train_tasks=["FetchReach", "FetchPush", "FetchPickAndPlace"])
    assert multi.epochs == 300 and multi.inner_updates == 10  # no gargaml values for mtl
    gmulti = load_config("budget", [], algorithm="gargaml",
                         train_tasks=["FetchReach", "FetchPush", "FetchPickAndPlace"])
    assert gmulti.epochs == 50 and gmulti.inner_updates == 1  # multitask section's own per_algorithm
    # the same share of scripted episodes for every algorithm on every task (experiment 1's arms and
    # experiment 2's pre-training see the same data): 1 of 4 on PickAndPlace, none elsewhere
    for task, share in (("FetchReach", 0), ("FetchPush", 0), ("FetchPickAndPlace", 1), ("FetchSlide", 0)):
        for algorithm in ("sac_her", "mtl", "gargaml"):
            cfg = load_config("budget", [], algorithm=algorithm, task=task, train_tasks=[task])
            assert (cfg.scripted_envs, cfg.num_envs) == (share, 4), (algorithm, task)
    assert multi.scripted_envs == gmulti.scripted_envs == 0 and push.scripted_envs == 0
    for algorithm in ("sac_her", "mtl", "gargaml"):  # every algorithm x task of the preset loads
        for task in ("FetchReach", "FetchPush", "FetchPickAndPlace", "FetchSlide"):
            load_config("budget", [], algorithm=algorithm, task=task, train_tasks=[task])
    # user values override every section; the saved config is flat and loads back the same
    assert load_config("budget", ["epochs=3"], algorithm="sac_her", task="FetchPush").epochs == 3
    assert load_config("budget", [], algorithm="sac_her", task="FetchPush", epochs=4).epochs == 4
    assert load_config("paper_gargaml").meta_iterations_per_cycle == 1


def test_malformed_preset_sections_are_clear_errors(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("per_task: [FetchPush]\n")
    with pytest.raises(ConfigError, match="per_task"):
        load_config(str(bad))
    bad.write_text("per_task: {FetchPush: {epochz: 3}}\n")
    with pytest.raises(ConfigError, match="unknown config key"):
        load_config(str(bad), [], task="FetchPush")


@pytest.mark.parametrize("override, key", [
    ("actor_lr=.nan", "actor_lr"), ("tau=nan", "tau"), ("gamma=inf", "gamma"), ("gamma=1.0", "gamma"),
    ("critic_lr=-1", "critic_lr"), ("buffer_size=0", "buffer_size"), ("torch_threads=0", "torch_threads"),
    ("hidden_sizes=[-1]", "hidden_sizes"), ("hidden_sizes=[]", "hidden_sizes"), ("k_her=-1", "k_her"),
    ("seed=-1", "seed"), (f"seed={2 ** 70}", "seed"), ("meta_iterations=0", "meta_iterations"),
    ("random_eps=1.5", "random_eps"), ("log_std_min=3", "log_std_min"), ("n_step=0", "n_step"),
    ("eval_tasks=[1, 2]", "eval_tasks"),
    # values that were accepted and then hung or exhausted memory (issue 22, item 5)
    ("n_step=51", "n_step"), ("n_step=1000", "n_step"), ("k_her=17", "k_her"), ("k_her=1000", "k_her"),
    ("torch_threads=1000", "torch_threads"),
])
def test_nonsensical_hyper_parameters_are_refused_naming_the_key(override, key):
    """Bad values are refused when the config is built (before any simulator or file exists)."""
    with pytest.raises(ConfigError, match=f"^{key} must be"):
        load_config("fast", [override])


@pytest.mark.parametrize("name", available_presets())
def test_every_preset_validates_and_sets_what_it_says(name):
    """Each preset loads, and every value it gives for its own algorithm and task (top level,
    then its per_algorithm / per_task sections) is the config's value."""
    from gargaml_learner.core.config import load_preset, resolve_sections
    cfg = load_config(name)
    values = resolve_sections(load_preset(name), {})
    assert values, name
    for key, value in values.items():
        assert getattr(cfg, key) == value, (name, key)
    if name.startswith("paper_"):  # paper_<algorithm>
        assert cfg.algorithm == name.removeprefix("paper_")


def test_preset_sections_apply_to_the_run_they_name():
    """budget: per_task.FetchPush.per_algorithm.gargaml halves Push's epochs for gargaml only;
    several train tasks take the multitask section."""
    assert load_config("budget", ["algorithm=sac_her", "task=FetchPush"]).epochs == 130
    assert load_config("budget", ["algorithm=gargaml", "train_tasks=[FetchPush]"]).epochs == 65
    multi = load_config("budget", ["algorithm=gargaml", "train_tasks=[FetchReach, FetchPush]"])
    assert multi.epochs == 50 and multi.eval_tasks == ["FetchReach", "FetchPush", "FetchPickAndPlace"]
    assert load_config("budget", ["algorithm=mtl", "train_tasks=[FetchReach, FetchPush]"]).epochs == 300


def test_removed_keys_are_rejected_with_the_reason(tmp_path):
    """vmap_tasks is gone (one code path): presets, saved run configs and --set all say so."""
    with pytest.raises(ConfigError, match="'vmap_tasks' was removed: .*vmapped"):
        load_config("fast", ["vmap_tasks=false"])
    with pytest.raises(ConfigError, match="'vmap_tasks' was removed"):
        load_config(None, vmap_tasks=True)
    saved = {**load_config("fast").to_dict(), "vmap_tasks": True}
    (tmp_path / "config.yaml").write_text(yaml.safe_dump(saved))
    with pytest.raises(ConfigError, match="'vmap_tasks' was removed"):
        load_config(str(tmp_path / "config.yaml"))
    assert "vmap_tasks" not in Config.valid_keys()


@pytest.mark.parametrize("task", ["FetchReach", "FetchPush", "FetchPickAndPlace", "FetchSlide", "multitask"])
def test_budget_gives_every_algorithm_the_same_env_steps_and_updates(task):
    """Arms are compared at equal env steps: on each task (and the multitask pre-training) the budget
    preset gives SAC+HER, MTL and GARGAML the same training env steps over a run, and SAC+HER and
    GARGAML the same gradient updates (meta-iterations) per env step."""
    tasks = ["FetchReach", "FetchPush", "FetchPickAndPlace"] if task == "multitask" else [task]
    cfgs = {a: load_config("budget", [], algorithm=a, task=tasks[0], train_tasks=tasks)
            for a in (("mtl", "gargaml") if task == "multitask" else ("sac_her", "mtl", "gargaml"))}
    steps = {a: c.epochs * c.env_steps_per_epoch for a, c in cfgs.items()}
    assert len(set(steps.values())) == 1, steps
    if task != "multitask":
        s, g = cfgs["sac_her"], cfgs["gargaml"]
        assert s.cycles * s.gradient_updates * g.env_steps_per_epoch == \
            g.cycles * g.meta_iterations_per_cycle * s.env_steps_per_epoch


@pytest.mark.parametrize("algorithm", ["sac_her", "gargaml"])
def test_env_steps_per_epoch_is_what_an_epoch_collects(algorithm):
    from gargaml_learner.core import Trainer
    from gargaml_learner.envs import make_env
    cfg = load_config("fast", [f"algorithm={algorithm}", "task=FetchReach", "train_tasks=[FetchReach]", "num_envs=2",
                               "episodes_per_epoch=6", "cycles=2", "gradient_updates=1", "meta_iterations=1",
                               "inner_updates=1", "batch_size=8", "meta_batch_size=8", "hidden_sizes=[8]",
                               "eval_episodes=2", "progress=false", "buffer_size=2000", "max_episode_steps=10"])
    trainer = Trainer(cfg, make_env(cfg))
    trainer.train_epoch()
    assert trainer.env_steps == cfg.env_steps_per_epoch == (2 * 4 if algorithm == "sac_her" else 2 * 6) * 10


def test_largest_accepted_values_of_the_capped_keys():
    """The caps sit at the documented edges: n_step = max_episode_steps, k_her = MAX_K_HER."""
    from gargaml_learner.core.config import MAX_K_HER, MAX_TORCH_THREADS
    c = load_config("fast", ["max_episode_steps=20", "n_step=20", f"k_her={MAX_K_HER}",
                             f"torch_threads={MAX_TORCH_THREADS}"])
    assert (c.n_step, c.k_her, c.torch_threads) == (20, MAX_K_HER, MAX_TORCH_THREADS)
    with pytest.raises(ConfigError, match=r"^n_step must be an integer in \[1, max_episode_steps = 20\]"):
        load_config("fast", ["max_episode_steps=20", "n_step=21"])


# ---------------------------------------------------------------------------- bounded YAML (issue 22, item 4)
@pytest.mark.parametrize("where", ["preset", "run config", "override"])
def test_yaml_aliases_are_refused_with_a_short_message(tmp_path, where):
    """Presets, a run's config.yaml and --set values refuse aliases before expanding them, and
    the message quotes no expanded value."""
    from gargaml_learner.core.config import load_run_config
    text = alias_bomb("train_tasks")
    (tmp_path / "config.yaml").write_text(text)
    load = {"preset": lambda: load_config(str(tmp_path / "config.yaml")),
            "run config": lambda: load_run_config(tmp_path),
            "override": lambda: load_config("fast", ["train_tasks=" + text])}[where]
    with pytest.raises(ConfigError, match="uses the alias") as e:
        load()
    assert len(str(e.value)) < 500 and str(e.value).count("lol") <= 9  # the raw prefix at most


def test_oversized_deep_or_unbuildable_yaml_is_refused(tmp_path):
    from gargaml_learner.safe_yaml import MAX_BYTES, MAX_DEPTH
    cases = {"big.yaml": ("epochs: 3\n# " + "x" * MAX_BYTES + "\n", "over the 1 MiB"),
             "deep.yaml": ("hidden_sizes: " + "[" * (MAX_DEPTH + 1) + "]" * (MAX_DEPTH + 1) + "\n", "nested more than"),
             "digits.yaml": ("epochs: " + "1" * 5000 + "\n", "cannot be read"),
             "nul.yaml": ("epochs: 3\x00\n", "is not valid YAML")}
    for name, (text, needle) in cases.items():
        (tmp_path / name).write_text(text)
        with pytest.raises(ConfigError, match=needle) as e:
            load_config(str(tmp_path / name))
        assert len(str(e.value)) < 600, name


def test_error_messages_quote_a_short_prefix_of_a_huge_value():
    for override in ("algorithm=" + "a" * 100_000, "task=[" + ", ".join(["x"] * 50_000) + "]",
                     "epochs=" + "z" * 100_000, "no" * 50_000 + "=1", "reward_type=" + "r" * 100_000):
        with pytest.raises(ConfigError) as e:
            load_config("fast", [override])
        assert len(str(e.value)) < 1500, (override[:20], str(e.value)[:200])


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.recursive(st.one_of(st.integers(-10, 10), st.text("ab", max_size=3)),
                         lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                 st.dictionaries(st.text("xyz", min_size=1, max_size=2), inner,
                                                                 max_size=3)),
                         max_leaves=30),
       alias=st.booleans())
def test_bounded_reader_equals_safe_load_without_aliases_and_refuses_any_alias(data, alias):
    """Hypothesis: nested YAML without aliases reads as yaml.safe_load does; the same value
    written twice as an anchor and an alias to it is always refused (never expanded)."""
    from gargaml_learner.safe_yaml import YamlError, load_yaml_text
    doc = {"a": data, "b": data}  # the dumper writes a repeated list / dict as &id001 ... *id001
    if not alias:
        text = yaml.dump(doc, Dumper=_NoAliasDumper, default_flow_style=None)
        assert load_yaml_text(text) == yaml.safe_load(text) == doc
        return
    text = yaml.safe_dump(doc, default_flow_style=None)
    if "*" not in text:  # a scalar is never aliased: alias a list of it
        text = yaml.safe_dump({"a": [data], "b": None}, default_flow_style=None).replace("b: null", "b: *x")
        text = text.replace("a:", "a: &x", 1)
    with pytest.raises(YamlError, match="uses the alias"):
        load_yaml_text(text)


class _NoAliasDumper(yaml.SafeDumper):
    """Writes a repeated value out again instead of aliasing it."""

    def ignore_aliases(self, data):
        return True
