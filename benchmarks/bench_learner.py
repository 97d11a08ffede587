"""Learner throughput: our SAC / GARGAML vs Stable-Baselines3 SAC (torch, 1 thread).

    python benchmarks/bench_learner.py [--steps 1000] [--updates 200] [--repeats 3] [--no-sb3]

1. gradient updates/s at batch 256, [256, 256] nets, on one fixed batch:
   ours (float32, bfloat16-mixed), ours incl. HER sampling, SB3 ``SAC.train`` (its
   replay sampling patched to return the same fixed batch);
2. cost of one GARGAML meta-update of the critics (3 tasks, 10 inner steps,
   inner batch 256, meta batch 128): first- and second-order, and the inner
   adaptation (critic copies + actor copies);
3. env steps/s of full SAC+HER training at one gradient step per env step:
   ours (Trainer + in-process FetchVecEnv FetchReach) vs SB3 SAC + HerReplayBuffer
   on gymnasium-robotics FetchReach-v4, same step budget;
4. the arithmetic limit of section 1: the FLOPs of one update (counted by
   ``torch.utils.flop_counter``) against one thread's matmul rate at the update's
   widest shape, [256, 256] x [256, 256], in float32 and bfloat16. Their ratio is an
   upper bound on updates/s (the other matmuls are narrower and slower); with
   section 1 in the same run, each learner's share of that bound is printed.
Runs are interleaved (ours, SB3, ours, SB3 ...) in short blocks and medians
reported, since the machine is shared; rates are given per wall-clock second and
per CPU second of this process (``time.process_time``, robust to other
processes taking the core). Prints ratios.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
import warnings

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")
warnings.filterwarnings("ignore")

import numpy as np  # noqa: E402
import torch  # noqa: E402

torch.set_num_threads(1)

from gargaml_learner.core import load_config  # noqa: E402
from gargaml_learner.core.buffer import EpisodeReplayBuffer  # noqa: E402
from gargaml_learner.core.gargaml import Gargaml, TDData  # noqa: E402
from gargaml_learner.core.normalizer import GoalObsNormalizer  # noqa: E402
from gargaml_learner.core.sac import SAC  # noqa: E402

B, OBS, G, A, T = 256, 10, 3, 4, 50
EVAL_EPISODES = 50  # section 3: success after training, same budget for every learner


class Clock:
    """Wall-clock and process CPU time since construction."""

    def __init__(self) -> None:
        self.wall, self.cpu = time.perf_counter(), time.process_time()

    def rates(self, n: float) -> tuple[float, float]:
        return n / (time.perf_counter() - self.wall), n / (time.process_time() - self.cpu)


def timed(fn, n: int, warmup: int = 10) -> tuple[float, float]:
    """(calls per wall second, calls per CPU second) of fn() over n calls after warm-up."""
    for _ in range(warmup):
        fn()
    clock = Clock()
    for _ in range(n):
        fn()
    return clock.rates(n)


def fixed_batch(batch: int = B, obs_dim: int = OBS) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(0)
    return {"obs": torch.randn(batch, obs_dim, generator=g), "goal": torch.randn(batch, G, generator=g),
            "next_obs": torch.randn(batch, obs_dim, generator=g),
            "action": torch.rand(batch, A, generator=g) * 2 - 1,
            "reward": (torch.rand(batch, generator=g) < 0.2).float()}


# ---------------------------------------------------------------------------------- 1. updates/s
def ours_update_fn(precision: str, with_sampling: bool = False, update: str = "autograd",
                   batch_size: int = B, obs_dim: int = OBS):
    torch.manual_seed(0)
    norm = GoalObsNormalizer(obs_dim, G)
    sac = SAC(obs_dim=obs_dim, goal_dim=G, action_dim=A, normalizer=norm, hidden_sizes=(256, 256), tau=0.05,
              precision=precision, update=update)
    if not with_sampling:
        batch = fixed_batch(batch_size, obs_dim)
        return lambda: sac.update(batch)
    from fetch_sim_node.sim import goal_reward
    buf = EpisodeReplayBuffer(capacity=100_000, max_episode_steps=T, obs_dim=OBS, goal_dim=G, action_dim=A,
                              reward_fn=goal_reward, rng=np.random.default_rng(0))
    rng = np.random.default_rng(0)
    buf.add_episodes(rng.normal(size=(200, T + 1, OBS)), rng.normal(0, 0.1, (200, T + 1, G)),
                     rng.normal(0, 0.1, (200, G)), rng.uniform(-1, 1, (200, T, A)))
    return lambda: sac.update(buf.sample(B).to_torch())


def sb3_update_fn():
    import gymnasium as gym
    from stable_baselines3 import SAC as SB3SAC
    from stable_baselines3.common.logger import configure

    class FlatEnv(gym.Env):
        observation_space = gym.spaces.Box(-np.inf, np.inf, (OBS + G,), np.float32)
        action_space = gym.spaces.Box(-1, 1, (A,), np.float32)

        def reset(self, seed=None, options=None):
            return np.zeros(OBS + G, np.float32), {}

        def step(self, a):
            return np.zeros(OBS + G, np.float32), 0.0, False, False, {}

    model = SB3SAC("MlpPolicy", FlatEnv(), batch_size=B, learning_starts=0, tau=0.05, device="cpu",
                   policy_kwargs=dict(net_arch=[256, 256]), seed=0)
    model.set_logger(configure(None, []))
    rng = np.random.default_rng(0)
    for _ in range(B):
        model.replay_buffer.add(rng.normal(size=(1, OBS + G)), rng.normal(size=(1, OBS + G)),
                                rng.uniform(-1, 1, (1, A)), rng.random(1) < 0.2, np.zeros(1), [{}])
    batch = model.replay_buffer.sample(B)
    model.replay_buffer.sample = lambda *a, **k: batch
    return lambda: model.train(gradient_steps=1, batch_size=B)


# ---------------------------------------------------------------------------------- 2. GARGAML
def gargaml_costs(reps: int) -> dict[str, float]:
    cfg = load_config("paper_gargaml", ["train_tasks=[FetchReach, FetchPush, FetchPickAndPlace]"])
    obs_dim, in_dim, n_tasks, k = 25, 28, 3, cfg.inner_updates
    g = torch.Generator().manual_seed(0)
    inner = TDData(torch.randn(n_tasks, k, B, in_dim, generator=g), torch.rand(n_tasks, k, B, A, generator=g) * 2 - 1,
                   torch.rand(n_tasks, k, B, generator=g))
    meta = TDData(torch.randn(n_tasks, cfg.meta_batch_size, in_dim, generator=g),
                  torch.rand(n_tasks, cfg.meta_batch_size, A, generator=g) * 2 - 1,
                  torch.rand(n_tasks, cfg.meta_batch_size, generator=g))
    out = {}
    adapted = None
    for second_order in (False, True):
        cfg.second_order = second_order
        algo = Gargaml(cfg, obs_dim, G, A, lambda ag, goal: np.zeros(ag.shape[:-1]), np.random.default_rng(0))
        if adapted is None:
            out["inner_adapt_ms"] = 1000.0 / timed(lambda: algo.inner_adapt(inner), max(2, reps // 2), 1)[1]
            adapted = algo.inner_adapt(inner)[0]
        # first order: what training runs, on the critic copies the inner loop has just adapted;
        # second order differentiates through the inner steps again
        key = f"meta_update_{'second' if second_order else 'first'}_order_ms"
        out[key] = 1000.0 / timed(lambda: algo.meta_update_critic(inner, meta, adapted), reps, 2)[1]
    return out


# ---------------------------------------------------------------------------------- 3. training
def ours_training(steps: int, precision: str, num_envs: int = 1, update: str = "autograd"
                  ) -> tuple[float, float, int]:
    from fetch_sim_node.sim import FetchVecEnv
    from gargaml_learner.core import Trainer
    per_cycle = T * num_envs
    cfg = load_config("fast", ["task=FetchReach", f"num_envs={num_envs}", "cycles=1",
                               f"episodes_per_epoch={num_envs}", f"gradient_updates={per_cycle}",
                               "eval_episodes=0", f"epochs={max(1, steps // per_cycle)}", "progress=false",
                               f"precision={precision}", f"sac_update={update}", "batch_size=256", "hidden_sizes=[256, 256]"])
    trainer = Trainer(cfg, FetchVecEnv(num_envs, task="FetchReach", seed=0))
    clock = Clock()
    trainer.train()
    rates = clock.rates(trainer.env_steps)
    # goal split "all" = gymnasium-robotics' own goal distribution, as SB3 is evaluated on
    success = trainer.evaluate(task="FetchReach", goal_split="all", episodes=EVAL_EPISODES)
    return (*rates, trainer.algo.grad_updates, success)


def sb3_training(steps: int) -> tuple[float, float, int]:
    import gymnasium as gym
    import gymnasium_robotics
    from stable_baselines3 import SAC as SB3SAC
    from stable_baselines3 import HerReplayBuffer
    gym.register_envs(gymnasium_robotics)
    env = gym.make("FetchReach-v4")
    model = SB3SAC("MultiInputPolicy", env, replay_buffer_class=HerReplayBuffer,
                   replay_buffer_kwargs=dict(n_sampled_goal=4, goal_selection_strategy="future"),
                   learning_starts=T, batch_size=B, train_freq=1, gradient_steps=1, gamma=0.98, tau=0.05,
                   policy_kwargs=dict(net_arch=[256, 256]), device="cpu", seed=0, verbose=0)
    clock = Clock()
    model.learn(steps)
    rates = clock.rates(steps)
    successes = []
    for episode in range(EVAL_EPISODES):  # deterministic policy, success at the episode's last step
        obs, _ = env.reset(seed=10_000 + episode)
        for _ in range(T):
            obs, _, _, _, info = env.step(model.predict(obs, deterministic=True)[0])
        successes.append(bool(info["is_success"]))
    return (*rates, int(model._n_updates), float(np.mean(successes)))


# ------------------------------------------------------------------------ 4. the arithmetic limit
def update_flops(batch_size: int = B, obs_dim: int = OBS) -> int:
    """FLOPs of one float32 SAC update at batch B (critic, actor and temperature steps), counted on
    the hand-derived update (the autograd one's count is within 1 %: 0.570 against 0.573 GFLOP)."""
    from torch.utils.flop_counter import FlopCounterMode
    fn = ours_update_fn("float32", update="manual", batch_size=batch_size, obs_dim=obs_dim)
    fn()
    with FlopCounterMode(display=False) as counter:
        fn()
    return counter.get_total_flops()


def matmul_gflops(dtype: torch.dtype, block_s: float = 1.0, batch_size: int = B, cpu: bool = False) -> float:
    """One thread's rate (GFLOP/s) of [B, 256] x [256, 256] in `dtype`, median of 3 blocks of ~block_s
    (``cpu``: per CPU second of this process, not per wall second)."""
    g = torch.Generator().manual_seed(0)
    a, w = torch.randn(batch_size, 256, generator=g).to(dtype), torch.randn(256, 256, generator=g).to(dtype)
    n = max(10, int(block_s * timed(lambda: torch.mm(a, w), 20, 5)[0]))  # emulated bf16 is ~20x slower
    rates = [timed(lambda: torch.mm(a, w), n, 5)[int(cpu)] for _ in range(3)]
    return statistics.median(rates) * 2 * batch_size * 256 * 256 / 1e9


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--updates", type=int, default=200, help="updates per timing of section 1")
    p.add_argument("--repeats", type=int, default=3, help="interleaved repeats (medians reported)")
    p.add_argument("--steps", type=int, default=1000, help="env-step budget of section 3")
    p.add_argument("--train-repeats", type=int, default=2, help="interleaved repeats of section 3")
    p.add_argument("--meta-reps", type=int, default=5)
    p.add_argument("--no-sb3", action="store_true")
    p.add_argument("--sections", default="123", help="any of 1234 (4: the arithmetic limit)")
    args = p.parse_args(argv)
    have_sb3 = not args.no_sb3
    if have_sb3:
        try:
            import stable_baselines3
            print(f"stable-baselines3 {stable_baselines3.__version__}, torch {torch.__version__}, 1 thread")
        except ImportError:
            print("stable-baselines3 not installed: SB3 columns skipped")
            have_sb3 = False

    if "1" in args.sections:
        fns = {"ours float32": ours_update_fn("float32"), "ours bfloat16": ours_update_fn("bfloat16"),
               "ours float32 manual": ours_update_fn("float32", update="manual"),
               "ours bfloat16 manual": ours_update_fn("bfloat16", update="manual"),
               "ours float32 compiled": ours_update_fn("float32", update="compiled"),
               "ours bfloat16 compiled": ours_update_fn("bfloat16", update="compiled"),
               "ours bfloat16 compiled + HER sampling": ours_update_fn("bfloat16", True, update="compiled"),
               "ours float32 + HER sampling": ours_update_fn("float32", True)}
        if have_sb3:
            fns["SB3 SAC.train"] = sb3_update_fn()
        res: dict[str, list[tuple[float, float]]] = {k: [] for k in fns}
        for k, fn in fns.items():
            timed(fn, 1, 20)  # warm up all before timing
        for _ in range(args.repeats):
            for k, fn in fns.items():
                res[k].append(timed(fn, args.updates, 2))
        print(f"\n[1] SAC gradient updates/s, batch {B}, [256, 256], median of {args.repeats} interleaved blocks "
              f"of {args.updates}")
        print(f"  {'':32s} {'per wall s':>12s} {'per CPU s':>12s}")
        med = {k: [statistics.median(r[i] for r in v) for i in (0, 1)] for k, v in res.items()}
        for k, (w, c) in med.items():
            ratio = (f"  ({w / med['SB3 SAC.train'][0]:.2f}x / {c / med['SB3 SAC.train'][1]:.2f}x SB3)"
                     if have_sb3 else "")
            print(f"  {k:32s} {w:12.1f} {c:12.1f}{ratio}")

    if "4" in args.sections:
        from gargaml_learner.core.sac import native_bf16_matmul
        flops = update_flops()
        rates = {"float32": matmul_gflops(torch.float32), "bfloat16": matmul_gflops(torch.bfloat16)}
        print(f"\n[4] arithmetic limit: {flops / 1e9:.3f} GFLOP per update (batch {B}); CPU "
              f"{torch.backends.cpu.get_cpu_capability()}, native bf16 matmuls: {native_bf16_matmul()}")
        for dtype, rate in rates.items():
            print(f"  [{B},256]x[256,256] {dtype:9s} {rate:8.1f} GFLOP/s -> at most {rate * 1e9 / flops:7.1f} updates/s")
        if "1" in args.sections:
            for k, (w, _) in med.items():
                # bf16 updates are mixed (hidden-layer matmuls only): the bf16 rate bounds them only
                # where it is the faster one, on a CPU with native bf16 matmuls
                if k.startswith("ours") and "sampling" not in k and ("bfloat16" not in k or native_bf16_matmul()):
                    bound = rates["bfloat16" if "bfloat16" in k else "float32"] * 1e9 / flops
                    print(f"  {k:32s} {w:8.1f} updates/s = {w / bound:5.1%} of its dtype's bound")
            if have_sb3:
                need = 3 * med["SB3 SAC.train"][0]
                print(f"  3x SB3 = {need:.1f} updates/s = {need * flops / 1e9:.1f} GFLOP/s sustained")

    if "2" in args.sections:
        costs = gargaml_costs(args.meta_reps)
        print("\n[2] GARGAML meta-update of the critics (3 tasks, 10 inner steps, batch 256, meta batch 128)")
        for k, v in costs.items():
            print(f"  {k:44s} {v:8.1f} ms")
        print(f"  second/first order: {costs['meta_update_second_order_ms'] / costs['meta_update_first_order_ms']:.2f}x")

    if "3" in args.sections:
        runs = {"ours float32 N=1": lambda: ours_training(args.steps, "float32"),
                "ours bfloat16 N=1": lambda: ours_training(args.steps, "bfloat16"),
                "ours bfloat16 compiled N=1": lambda: ours_training(args.steps, "bfloat16", update="compiled"),
                "ours float32 N=4": lambda: ours_training(args.steps, "float32", 4)}
        if have_sb3:
            runs["SB3 SAC+HER FetchReach-v4"] = lambda: sb3_training(args.steps)
        res3: dict[str, list[tuple[float, int]]] = {k: [] for k in runs}
        for _ in range(max(1, args.train_repeats)):
            for k, fn in runs.items():
                res3[k].append(fn())
        print(f"\n[3] full SAC+HER training, 1 gradient step per env step, {args.steps} env steps, "
              f"median of {len(next(iter(res3.values())))}")
        print(f"  {'':32s} {'steps/wall s':>12s} {'steps/CPU s':>12s} {'success':>8s}  (deterministic, "
              f"{EVAL_EPISODES} episodes, goals over the whole region)")
        med3 = {k: [statistics.median(r[i] for r in v) for i in (0, 1, 3)] for k, v in res3.items()}
        sb = med3.get("SB3 SAC+HER FetchReach-v4")
        for k, (w, c, succ) in med3.items():
            ratio = f"  ({w / sb[0]:.2f}x / {c / sb[1]:.2f}x SB3)" if sb else ""
            print(f"  {k:32s} {w:12.1f} {c:12.1f} {succ:8.2f}  {res3[k][0][2]} updates{ratio}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
