"""Trainer on the toy point-mass env: callbacks, metrics CSV, checkpoints, exact resume,
determinism, offline buffer fill, fine-tuning init."""
from __future__ import annotations

import csv

import numpy as np
import pytest
import torch

from gargaml_learner.core import (METRIC_COLUMNS, CheckpointError, ConfigError, Trainer, load_checkpoint,
                                  load_config)
from toy_env import PointMassVecEnv, toy_goal_reward
from gargaml_learner.core.checkpoint import save_init
from gargaml_learner.core.run_dir import metric_columns
from gargaml_learner.envs import from_policy, make_env, resume_in_process

torch.set_num_threads(1)
TINY = ["task=PointReach", "train_tasks=[PointReach, PointSlow]", "eval_task=PointReach", "max_episode_steps=10",
        "episodes_per_epoch=4", "gradient_updates=5", "batch_size=32", "meta_batch_size=16", "inner_updates=2",
        "hidden_sizes=[32, 32]", "eval_episodes=2", "progress=false", "buffer_size=2000"]


def trainer(tmp_path, name, *extra, num_envs=2, **kw):
    cfg = load_config("fast", [*TINY, *extra])
    return Trainer(cfg, PointMassVecEnv(num_envs, max_episode_steps=10), run_dir=tmp_path / name,
                   reward_fn=toy_goal_reward, **kw)


def read_csv(path, drop=("wall_time_s",)):
    with open(path) as f:
        return [{k: v for k, v in r.items() if k not in drop} for r in csv.DictReader(f)]


@pytest.mark.parametrize("algorithm", ["sac_her", "mtl", "gargaml"])
def test_same_seed_same_metrics_and_exact_resume(tmp_path, algorithm):
    a = trainer(tmp_path, "a", f"algorithm={algorithm}", "epochs=3")
    a.train()
    b = trainer(tmp_path, "b", f"algorithm={algorithm}", "epochs=3")
    b.train()
    rows_a = read_csv(tmp_path / "a" / "metrics.csv")
    assert len(rows_a) == 3 and rows_a == read_csv(tmp_path / "b" / "metrics.csv")
    # interrupted after epoch 2 (checkpoint), one more epoch started but lost, then resumed
    c = trainer(tmp_path, "c", f"algorithm={algorithm}", "epochs=3")
    c.train(epochs=2)
    ckpt = tmp_path / "c" / "checkpoints" / "last.pt"
    saved = ckpt.read_bytes()
    c.train_epoch()            # the lost epoch: its CSV row was written, its checkpoint is lost
    ckpt.write_bytes(saved)
    resumed = Trainer.resume(tmp_path / "c", PointMassVecEnv(2, max_episode_steps=10), reward_fn=toy_goal_reward)
    assert resumed.epoch == 2 and len(read_csv(tmp_path / "c" / "metrics.csv")) == 2
    resumed.train()
    assert read_csv(tmp_path / "c" / "metrics.csv") == rows_a
    for k, v in a.algo.sac.critic.state_dict().items():
        assert torch.equal(v, resumed.algo.sac.critic.state_dict()[k])


def test_metrics_csv_columns_and_config_saved(tmp_path):
    t = trainer(tmp_path, "m", "epochs=2", "algorithm=gargaml")
    t.train()
    with open(tmp_path / "m" / "metrics.csv") as f:
        reader = csv.DictReader(f)
        assert tuple(reader.fieldnames) == METRIC_COLUMNS
        rows = list(reader)
    assert [int(r["epoch"]) for r in rows] == [1, 2]
    assert all(r["meta_loss"] and r["post_adapt_success"] and r["test_success"] for r in rows)
    assert int(rows[-1]["env_steps"]) == t.env_steps > 0
    assert (tmp_path / "m" / "config.yaml").is_file() and (tmp_path / "m" / "checkpoints" / "last.pt").is_file()


@pytest.mark.parametrize("algorithm", ["sac_her", "mtl"])
def test_offline_epochs_train_on_filled_buffers_without_stepping(tmp_path, algorithm):
    src = trainer(tmp_path, "src", f"algorithm={algorithm}", "epochs=1")
    recorded = []
    src.collector.on_episode_end = lambda eps: recorded.extend(
        {"obs": eps.obs[i, :, :src.task_obs_dims[eps.task]], "ag": eps.ag[i], "g": eps.goal[i],
         "actions": eps.actions[i], "task": eps.task} for i in range(len(eps.success)) if eps.phase == "train")
    src.train()

    class NoEnv(PointMassVecEnv):
        def step(self, actions):
            raise AssertionError("offline epochs must not step the env")

    cfg = load_config("fast", [*TINY, f"algorithm={algorithm}", "epochs=2", "eval_episodes=0"])
    off = Trainer(cfg, NoEnv(2, max_episode_steps=10), run_dir=tmp_path / "off", reward_fn=toy_goal_reward)
    assert off.fill_buffer_from_transitions(recorded) == len(recorded) == 4
    rows = [off.train_offline_epoch(3) for _ in range(2)]
    n_tasks = 1 if algorithm == "sac_her" else len({r["task"] for r in recorded})
    assert off.algo.grad_updates == 6 * n_tasks and rows[-1]["epoch"] == 2 and np.isnan(rows[-1]["test_success"])
    assert (tmp_path / "off" / "checkpoints" / "last.pt").is_file()


def test_epoch_callback_runs_before_the_checkpoint(tmp_path):
    seen = []
    t = trainer(tmp_path, "order", "epochs=1")
    t.on_epoch_end = lambda row: seen.append((tmp_path / "order" / "checkpoints" / "last.pt").exists())
    t.train()
    assert seen == [False] and (tmp_path / "order" / "checkpoints" / "last.pt").exists()


def test_callbacks_see_every_transition_and_episode(tmp_path):
    transitions, episodes, epochs = [], [], []
    t = trainer(tmp_path, "cb", "epochs=1", on_transition=transitions.append, on_episode_end=episodes.append,
                on_epoch_end=epochs.append)
    t.train()
    train_tr = [tr for tr in transitions if tr["phase"] == "train"]
    assert sum(len(tr["reward"]) for tr in train_tr) == t.env_steps == 4 * 10
    assert {tr["phase"] for tr in transitions} == {"train", "eval"}
    tr = train_tr[0]
    assert tr["obs"].shape == (2, t.obs_dim) and tr["action"].shape == (2, 4) and tr["desired_goal"].shape == (2, 3)
    assert np.array_equal(train_tr[1]["obs"], tr["next_obs"])
    assert [e.phase for e in episodes].count("train") == 2 and episodes[0].success.shape == (2,)
    assert epochs[0]["epoch"] == 1


def test_checkpoint_round_trip_and_errors(tmp_path):
    t = trainer(tmp_path, "ck", "epochs=1")
    t.train()
    path = tmp_path / "ck" / "checkpoints" / "last.pt"
    state = load_checkpoint(path)
    assert state["format"] == "gargaml-checkpoint" and state["trainer"]["epoch"] == 1
    torch.load(path, weights_only=True)  # loadable without unpickling arbitrary objects
    t2 = trainer(tmp_path, "ck2", "epochs=1")
    t2.load_checkpoint(path)
    for k, v in t.algo.sac.actor.state_dict().items():
        assert torch.equal(v, t2.algo.sac.actor.state_dict()[k])
    assert torch.equal(t.algo.normalizer.obs.mean, t2.algo.normalizer.obs.mean)
    assert t2.algo.buffers["main"].size == t.algo.buffers["main"].size > 0
    # corrupt / foreign / missing files
    (tmp_path / "trunc.pt").write_bytes(path.read_bytes()[:1000])
    (tmp_path / "text.pt").write_text("hello")
    torch.save({"state_dict": {"w": torch.zeros(2)}}, tmp_path / "foreign.pt")
    for bad, match in (("trunc.pt", "not a readable"), ("text.pt", "not a readable"),
                       ("foreign.pt", "not a GARGAML checkpoint"), ("missing.pt", "does not exist")):
        with pytest.raises(CheckpointError, match=match):
            t2.load_checkpoint(tmp_path / bad)
    with pytest.raises(CheckpointError, match="sac_her"):
        trainer(tmp_path, "g", "algorithm=mtl").load_checkpoint(path)


@pytest.mark.parametrize("version, match", [
    (1.5, "damaged checkpoint version"), (-1, "damaged checkpoint version"), (0, "damaged checkpoint version"),
    (True, "damaged checkpoint version"), ("1", "damaged checkpoint version"), (None, "damaged checkpoint version"),
    (2, "newer than supported"),
])
def test_checkpoint_version_must_be_a_supported_integer(tmp_path, version, match):
    """A damaged version tag is refused, not rounded into a valid one (int(1.5) == 1 was accepted,
    and so were -1 and a missing tag) (issue 22, item 5)."""
    from gargaml_learner.core.checkpoint import FORMAT, VERSION, save_checkpoint
    path = save_checkpoint(tmp_path / "ck.pt", {"trainer": {}})
    assert load_checkpoint(path)["version"] == VERSION == 1
    state = torch.load(path, weights_only=True)
    if version is None:
        del state["version"]
    else:
        state["version"] = version
    torch.save(state, path)
    assert state["format"] == FORMAT
    with pytest.raises(CheckpointError, match=match):
        load_checkpoint(path)


def test_fine_tune_from_init_checkpoint(tmp_path):
    src = trainer(tmp_path, "init", "algorithm=mtl", "epochs=1")
    src.train()
    ft = trainer(tmp_path, "ft", "task=PointSlow", f"init_checkpoint={tmp_path / 'init' / 'checkpoints' / 'last.pt'}",
                 "epochs=1")
    for k, v in src.algo.sac.critic.state_dict().items():
        assert torch.equal(v, ft.algo.sac.critic.state_dict()[k])
    assert ft.algo.buffers["main"].size == 0 and ft.algo.grad_updates == 0
    for k, v in src.algo.sac.actor.state_dict().items():
        assert torch.equal(v, ft.algo.sac.actor.state_dict()[k])
    x = torch.randn(5, ft.obs_dim), torch.randn(5, 3)  # the init's normaliser statistics too
    assert torch.equal(ft.algo.normalizer.inputs(*x), src.algo.normalizer.inputs(*x))
    actor0 = {k: v.clone() for k, v in ft.algo.sac.actor.state_dict().items()}
    rows = ft.train()
    # it trained the fine-tuning task from there: one epoch of PointSlow, the actor moved on
    assert [r["task"] for r in rows] == ["PointSlow"] and rows[0]["epoch"] == 1
    assert ft.algo.grad_updates == ft.cfg.cycles * ft.cfg.gradient_updates
    assert set(ft.algo.buffers["main"].task_names) == {"PointSlow"}
    assert any(not torch.equal(v, actor0[k]) for k, v in ft.algo.sac.actor.state_dict().items())


@pytest.mark.parametrize("algorithm", ["mtl", "gargaml"])
def test_fine_tuning_from_the_init_file_is_fine_tuning_from_the_checkpoint(tmp_path, algorithm):
    """save_init keeps what a fine-tuning run reads of its init's checkpoint and nothing else: the run
    from init.pt (what a fresh machine has, results/<sweep>/<run>/init.pt) equals the run from last.pt."""
    src = trainer(tmp_path, "init", f"algorithm={algorithm}", "epochs=2")
    src.train()
    ckpt = tmp_path / "init" / "checkpoints" / "last.pt"
    init = save_init(ckpt, tmp_path / "init.pt", results_finished="2026-12-22T06:00:00Z")
    state = load_checkpoint(init)
    assert "buffers" not in state["algorithm"] and "rng" not in state and state["results_finished"]
    assert init.stat().st_size < ckpt.stat().st_size / 2
    runs = {}
    for name, path in (("from-checkpoint", ckpt), ("from-init", init)):
        trainer(tmp_path, name, "task=PointSlow", f"init_checkpoint={path}", "epochs=2").train()
        runs[name] = read_csv(tmp_path / name / "metrics.csv")
    assert len(runs["from-init"]) == 2 and runs["from-init"] == runs["from-checkpoint"]
    # it starts fine-tuning runs; resuming its own run from it is refused, naming why
    with pytest.raises(CheckpointError, match="only a fine-tuning init"):
        Trainer.resume(tmp_path / "init", PointMassVecEnv(2, max_episode_steps=10), checkpoint=init,
                       write_metrics=False, reward_fn=toy_goal_reward)


def test_fill_buffer_from_transitions_and_offline_epoch(tmp_path):
    t = trainer(tmp_path, "off", "algorithm=gargaml", "epochs=1")
    rng = np.random.default_rng(0)
    eps = [{"obs": rng.normal(size=(8, 6)), "ag": rng.normal(size=(8, 3)), "g": rng.normal(size=3),
            "actions": rng.uniform(-1, 1, (7, 4)), "task": "PointSlow"} for _ in range(3)]
    assert t.fill_buffer_from_transitions(eps) == 3
    buf = t.algo.buffer_for("PointSlow")
    assert buf.size == 3 and buf.length[0] == 7 and buf.task_names == ["PointSlow"]
    assert np.all(buf.obs[:3, :8, 6:] == 0)  # padded to obs_dim 9
    assert t.algo.normalizer.obs.count == 24
    assert t.fill_buffer_from_transitions(eps[:1], meta=True) == 1
    row = t.train_offline_epoch(2)        # gargaml: meta-iterations on stored data only
    assert row["epoch"] == 1 and np.isfinite(row["meta_loss"]) and t.algo.grad_updates == 2
    assert t.env_steps == 0
    with pytest.raises(ValueError):
        t.fill_buffer_from_transitions([{**eps[0], "actions": eps[0]["actions"][:3]}])


def test_eval_tasks_add_one_success_column_per_task(tmp_path):
    """Multitask runs report each training task's test success per epoch (metrics.csv columns)."""
    cfg = load_config("paper_mtl", ["epochs=2", "cycles=1", "episodes_per_epoch=2", "num_envs=2",
                                    "gradient_updates=2", "batch_size=16", "hidden_sizes=[16, 16]",
                                    "eval_episodes=2", "progress=false", "buffer_size=2000", "max_episode_steps=5",
                                    "train_tasks=[FetchReach, FetchPush]", "eval_tasks=[FetchReach, FetchPush]"])
    trainer = Trainer(cfg, make_env(cfg), run_dir=tmp_path / "run")
    rows = trainer.train()
    assert all(0.0 <= r["test_success_FetchReach"] <= 1.0 and 0.0 <= r["test_success_FetchPush"] <= 1.0 for r in rows)
    with open(tmp_path / "run" / "metrics.csv") as f:
        reader = csv.DictReader(f)
        assert reader.fieldnames[-2:] == ["test_success_FetchReach", "test_success_FetchPush"]
        assert len(list(reader)) == 2
    resumed = resume_in_process(tmp_path / "run")  # the rewritten CSV keeps the columns
    with open(tmp_path / "run" / "metrics.csv") as f:
        assert csv.DictReader(f).fieldnames == list(metric_columns(resumed.cfg))


def test_scripted_envs_act_with_the_controller_and_stay_out_of_train_success():
    """scripted_envs=1 of 2: row 0 of every training batch takes the task's scripted action (the
    demonstration lands in the buffer), row 1 the policy's; train success counts row 1 only;
    the deterministic evaluation never scripts."""
    from fetch_sim_node.sim.scripted import pick_and_place

    cfg = load_config("fast", ["algorithm=sac_her", "task=FetchPickAndPlace", "num_envs=2", "scripted_envs=1",
                               "random_eps=0", "cycles=1", "episodes_per_epoch=2", "gradient_updates=1",
                               "batch_size=8", "hidden_sizes=[8]", "eval_episodes=0", "progress=false",
                               "buffer_size=500", "epochs=1"])
    trainer = Trainer(cfg, make_env(cfg))
    train, greedy = trainer.algo.policy(scripted_task="FetchPickAndPlace"), trainer.algo.policy(deterministic=True)
    eps = trainer.collector.collect("FetchPickAndPlace", "train", 2, train)
    for t in (0, 10, 30):
        obs = {"observation": eps.obs[0, t], "desired_goal": eps.goal[0]}
        np.testing.assert_allclose(eps.actions[0, t], pick_and_place(obs), atol=1e-6)
        assert not np.allclose(eps.actions[1, t], pick_and_place({"observation": eps.obs[1, t],
                                                                  "desired_goal": eps.goal[1]}), atol=1e-3)
    evaluated = trainer.collector.collect("FetchPickAndPlace", "test", 2, greedy, phase="eval")
    assert not np.allclose(evaluated.actions[0, 0], pick_and_place(
        {"observation": evaluated.obs[0, 0], "desired_goal": evaluated.goal[0]}), atol=1e-3)
    from gargaml_learner.core.algorithms import policy_rows
    np.testing.assert_array_equal(policy_rows(4, 2, 1), [False, True, False, True])


def test_gargaml_pre_adaptation_episodes_get_the_same_scripted_share_and_post_adaptation_none():
    """scripted_envs=1 of 2 for GARGAML: row 0 of each pre-adaptation (R_i) batch is the scripted
    controller's, as for SAC+HER and MTL; the post-adaptation (R_meta_i) episodes are all the adapted
    actor's; train success counts the policy's rows only."""
    from fetch_sim_node.sim.scripted import pick_and_place

    cfg = load_config("fast", ["algorithm=gargaml", "train_tasks=[FetchPickAndPlace]", "num_envs=2",
                               "scripted_envs=1", "random_eps=0", "cycles=1", "episodes_per_epoch=2",
                               "meta_iterations=1", "inner_updates=1", "batch_size=8", "meta_batch_size=8",
                               "hidden_sizes=[8]", "eval_episodes=0", "progress=false", "buffer_size=500",
                               "epochs=1"])
    trainer = Trainer(cfg, make_env(cfg))
    seen, collect = [], trainer.collector.collect

    def recording_collect(*args, **kwargs):
        eps = collect(*args, **kwargs)
        seen.append(eps)
        return eps
    trainer.collector.collect = recording_collect
    row = trainer.train_epoch()

    def scripted(eps, i, t):
        return np.allclose(eps.actions[i, t], pick_and_place({"observation": eps.obs[i, t],
                                                              "desired_goal": eps.goal[i]}), atol=1e-6)
    by_phase = {eps.phase: eps for eps in seen}
    assert sorted(by_phase) == ["meta", "train"]
    assert all(scripted(by_phase["train"], 0, t) for t in (0, 10, 30))
    assert not any(scripted(by_phase[phase], i, 10) for phase, i in (("train", 1), ("meta", 0), ("meta", 1)))
    assert row["train_success"] == float(by_phase["train"].success[1])


def test_a_batch_with_no_instance_left_for_the_policy_is_refused():
    """scripted_envs must leave the policy an instance in every batch it acts in (a task group of the
    simulators may hold fewer instances than num_envs)."""
    cfg = load_config("fast", ["algorithm=sac_her", "task=FetchPickAndPlace", "num_envs=2", "scripted_envs=1",
                               "hidden_sizes=[8]", "progress=false", "buffer_size=500"])
    policy = Trainer(cfg, make_env(cfg)).algo.policy(scripted_task="FetchPickAndPlace")
    with pytest.raises(RuntimeError, match="leaves no env instance for the policy in a batch of 1"):
        policy(np.zeros((1, 25)), np.zeros((1, 3)))


@pytest.mark.parametrize("extra, message", [
    (["num_envs=2", "scripted_envs=2"], "scripted_envs must be"),
    (["num_envs=1", "scripted_envs=1", "algorithm=gargaml", "train_tasks=[FetchPush]"], "scripted_envs must be")])
def test_scripted_envs_is_checked(extra, message):
    with pytest.raises(ConfigError, match=message):
        load_config("fast", extra)


def test_policy_file_is_small_and_acts_as_the_checkpoint(tmp_path):
    """Each checkpoint also writes run_dir/policy.pt (config, actor, normaliser): a small file that
    evaluates exactly as the full training checkpoint does, and that `Trainer.from_policy` refuses
    clearly when it is damaged."""
    from gargaml_learner.core import CHECKPOINT_NAME, POLICY_NAME
    cfg = load_config("fast", ["task=FetchReach", "epochs=1", "num_envs=2", "episodes_per_epoch=2", "cycles=1",
                               "gradient_updates=3", "batch_size=32", "eval_episodes=2", "progress=false",
                               "buffer_size=2000"])
    Trainer(cfg, make_env(cfg), run_dir=tmp_path / "run").train()
    policy, checkpoint = tmp_path / "run" / POLICY_NAME, tmp_path / "run" / CHECKPOINT_NAME
    assert policy.stat().st_size < 1_000_000 < checkpoint.stat().st_size
    small, full = from_policy(policy), resume_in_process(tmp_path / "run", write_metrics=False)
    assert (small.epoch, small.env_steps) == (full.epoch, full.env_steps) == (1, full.env_steps)
    for p_small, p_full in zip(small.algo.sac.actor.parameters(), full.algo.sac.actor.parameters()):
        assert torch.equal(p_small, p_full)
    obs, goal = np.random.default_rng(0).normal(size=(4, small.obs_dim)), np.zeros((4, 3))
    np.testing.assert_array_equal(small.algo.policy(deterministic=True)(obs, goal),
                                  full.algo.policy(deterministic=True)(obs, goal))
    assert from_policy(checkpoint).epoch == 1       # a training checkpoint works too
    policy.write_bytes(policy.read_bytes()[:2000])
    with pytest.raises(CheckpointError, match="policy.pt"):
        from_policy(policy)


def test_rewards_and_scripted_policies_come_from_the_env_or_the_caller(tmp_path):
    """The core imports no simulator (issue 24): HER's reward is the env's compute_reward unless a
    reward_fn is given; scripted rows act with Trainer(scripted_policy_for=) or the env's own, and a
    scripted collection with neither is a clear error; no env at all is one too."""
    cfg = load_config("fast", [*TINY, "algorithm=sac_her", "num_envs=2", "scripted_envs=1", "random_eps=0"])
    env = PointMassVecEnv(2, max_episode_steps=10)
    t = Trainer(cfg, env)
    assert t.reward_fn == env.compute_reward and t.algo.reward_fn == env.compute_reward
    with pytest.raises(RuntimeError, match="scripted_envs=1 needs a scripted policy for PointReach"):
        t.algo.policy(scripted_task="PointReach")
    t.algo.policy()  # no scripted rows asked for: fine

    asked = []

    def scripted_policy_for(task):
        asked.append(task)
        return lambda obs, goal: np.full((obs.shape[0], 4), 0.5)
    t = Trainer(cfg, env, scripted_policy_for=scripted_policy_for)
    a = t.algo.policy(scripted_task="PointReach")(np.zeros((2, t.obs_dim), np.float32), np.zeros((2, 3), np.float32))
    assert asked == ["PointReach"] and np.all(a[0] == 0.5) and not np.all(a[1] == 0.5)
    with pytest.raises(TypeError, match="Trainer needs an env"):
        Trainer(cfg)


def test_the_simulators_expose_their_scripted_policies():
    from fetch_sim_node.sim import FetchVecEnv
    from fetch_sim_node.sim.scripted import pick_and_place
    from gargaml_learner.ros.offline_env import OfflineEnv
    from gargaml_learner.ros.sim_client import RosSimClient
    obs = {"observation": np.linspace(-0.1, 0.1, 25), "desired_goal": np.array([1.3, 0.7, 0.5])}
    for cls in (FetchVecEnv, RosSimClient):
        act = cls.scripted_policy_for("FetchPickAndPlace")(obs["observation"][None], obs["desired_goal"][None])
        np.testing.assert_array_equal(act[0], pick_and_place(obs))
    ag, g = np.zeros((2, 3)), np.array([[0.0, 0.0, 0.01], [0.0, 0.0, 0.5]])
    np.testing.assert_array_equal(OfflineEnv("FetchPush", 50, "negative").compute_reward(ag, g, {}), [0.0, -1.0])
    np.testing.assert_array_equal(make_env(load_config("fast", ["num_envs=1"])).compute_reward(ag, g), [1.0, 0.0])


def _stored_episodes(n: int, obs_size: int = 6) -> list[dict]:
    rng = np.random.default_rng(0)
    return [{"obs": rng.normal(size=(8, obs_size)), "ag": rng.normal(size=(8, 3)), "g": rng.normal(size=3),
             "actions": rng.uniform(-1, 1, (7, 4)), "task": "PointReach"} for _ in range(n)]


def test_the_one_loop_runs_offline_epochs_checks_before_each_and_drives_the_reporter(tmp_path, capsys):
    """Trainer.train is the only epoch loop (issue 24): `gargaml train` hands it offline epochs,
    its stop check (before each epoch) and its progress reporter; the reporter prints one line
    per epoch and its bar is closed however the loop ends."""
    from gargaml_learner.core import ProgressReporter
    cfg = load_config("fast", [*TINY, "algorithm=sac_her", "epochs=3", "eval_episodes=0"])
    reporter = ProgressReporter(cfg, enabled=False)
    before = []

    def stop_at_epoch_2() -> None:
        before.append(t.epoch)
        if t.epoch == 2:
            raise KeyboardInterrupt

    t = Trainer(cfg, PointMassVecEnv(2, max_episode_steps=10), run_dir=tmp_path / "run", reward_fn=toy_goal_reward,
                before_epoch=stop_at_epoch_2, progress=reporter)
    assert t.progress is reporter and t.fill_buffer_from_transitions(_stored_episodes(3)) == 3
    with pytest.raises(KeyboardInterrupt):
        t.train(offline=True, offline_updates=2)
    assert before == [0, 1, 2] and t.epoch == 2 and t.algo.grad_updates == 4 and t.env_steps == 0
    assert [r["epoch"] for r in read_csv(tmp_path / "run" / "metrics.csv")] == ["1", "2"]
    lines = capsys.readouterr().out.splitlines()
    assert [line[:11] for line in lines] == ["epoch   1/3", "epoch   2/3"] and reporter.bar is None
    # progress=True: a reporter of the run's config; False: none
    assert isinstance(Trainer(cfg, PointMassVecEnv(2, max_episode_steps=10), progress=True).progress, ProgressReporter)
    assert Trainer(cfg, PointMassVecEnv(2, max_episode_steps=10)).progress is None  # cfg.progress is false


def test_no_epoch_loop_or_progress_bar_outside_the_core():
    """One epoch loop and one progress reporter in the code base (issue 24): no module outside
    core/ runs epochs itself (train_epoch / train_offline_epoch) or imports tqdm but core/progress.py."""
    import ast
    from pathlib import Path
    import gargaml_learner
    root = Path(gargaml_learner.__file__).parent
    loops, bars = [], []
    for f in sorted(root.rglob("*.py")):
        tree = ast.parse(f.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Attribute) and node.attr in ("train_epoch", "train_offline_epoch"):
                loops.append(f.relative_to(root).as_posix())
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            if any(n.split(".")[0] == "tqdm" for n in names):
                bars.append(f.relative_to(root).as_posix())
    assert set(loops) <= {"core/trainer.py"} and "core/trainer.py" in loops
    assert bars == ["core/progress.py"]


def test_load_policy_acts_as_the_trainer_with_no_env(tmp_path):
    """core.load_policy (`gargaml run`, videos): the run's evaluation task and the deterministic
    action of its policy file or checkpoint, smaller observations zero-padded; a damaged file is
    a CheckpointError naming it."""
    from gargaml_learner.core import CHECKPOINT_NAME, POLICY_NAME, load_policy
    t = trainer(tmp_path, "run", "algorithm=mtl", "epochs=1")
    t.train()
    assert t.obs_dim == 9  # PointReach's 6, PointSlow's 9
    obs, goal = np.random.default_rng(1).normal(size=6).astype(np.float32), np.array([0.1, -0.2, 0.3])
    padded = np.zeros((1, 9), np.float32)
    padded[0, :6] = obs
    expected = t.algo.policy(deterministic=True)(padded, goal[None].astype(np.float32))[0]
    for name in (POLICY_NAME, CHECKPOINT_NAME):
        task, act = load_policy(tmp_path / "run" / name, goal_size=3, action_size=4)
        assert task == "PointReach"
        np.testing.assert_array_equal(act(obs, goal), expected)
    damaged = tmp_path / "damaged.pt"
    damaged.write_bytes((tmp_path / "run" / POLICY_NAME).read_bytes()[:2000])
    with pytest.raises(CheckpointError, match="damaged.pt"):
        load_policy(damaged, goal_size=3, action_size=4)
    with pytest.raises(CheckpointError, match="not a usable gargaml policy"):
        load_policy(tmp_path / "run" / POLICY_NAME, goal_size=3, action_size=7)  # another network's shapes
