"""Ours (SAC+HER, `budget` preset) vs the peer (SB3 2.9.2 SAC + HerReplayBuffer on
gymnasium-robotics FetchPush-v4), side by side, the same env-step budget.

    python benchmarks/bench_push_peer.py [--steps 200000] [--eval-every 10000] [--seed 1] [--only ours|sb3]

Both run in this process, one after the other (1 torch thread each), with the
same schedule: 200 env steps, then 50 updates of batch 512; gamma 0.98, tau
0.05, lr 1e-3, [256, 256], HER future k = 4, initial temperature 0.1. SB3 keeps
its own defaults elsewhere (one env, 1-step returns, no random actions,
float32). Both train on the reference goal distribution (our goal split "all",
not the zones A-C of experiment 1). Every ``--eval-every`` env steps both are
evaluated with the deterministic policy on 20 episodes of that distribution;
success = goal reached at the last step. Prints both success-vs-steps curves,
the wall time of each, the wall time to 90 % (or that the budget ran out
first), and the ratio.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
import warnings

os.environ.setdefault("OMP_NUM_THREADS", "1")
warnings.filterwarnings("ignore")

import numpy as np  # noqa: E402
import torch  # noqa: E402

torch.set_num_threads(1)
EVAL_EPISODES, TARGET = 20, 0.9


def run_ours(steps: int, eval_every: int, seed: int) -> list[tuple[int, float, float]]:
    from gargaml_learner.core import Trainer, load_config
    from gargaml_learner.envs import make_env
    # the peer trains and is evaluated on gymnasium-robotics' own goal distribution: so do we here
    cfg = load_config("budget", ["progress=false", f"seed={seed}", "eval_episodes=0", "train_goal_split=all"],
                      algorithm="sac_her", task="FetchPush")
    per_epoch = cfg.episodes_per_epoch * cfg.max_episode_steps
    cfg.epochs = max(1, steps // per_epoch)
    trainer = Trainer(cfg, make_env(cfg))
    curve, t0, train_s = [], time.perf_counter(), 0.0
    while trainer.epoch < cfg.epochs:
        t = time.perf_counter()
        trainer.train_epoch()
        train_s += time.perf_counter() - t
        if trainer.env_steps % eval_every < per_epoch or trainer.epoch == cfg.epochs:
            success = trainer.evaluate(goal_split="all", episodes=EVAL_EPISODES)
            curve.append((trainer.env_steps, train_s, success))
            print(f"  ours  {trainer.env_steps:7d} steps  {train_s:7.0f} s  success {success:.2f}", flush=True)
    return curve


def run_sb3(steps: int, eval_every: int, seed: int) -> list[tuple[int, float, float]]:
    import gymnasium as gym
    import gymnasium_robotics
    from stable_baselines3 import SAC, HerReplayBuffer
    from stable_baselines3.common.callbacks import BaseCallback
    gym.register_envs(gymnasium_robotics)
    env, eval_env = gym.make("FetchPush-v4"), gym.make("FetchPush-v4")
    model = SAC("MultiInputPolicy", env, replay_buffer_class=HerReplayBuffer,
                replay_buffer_kwargs=dict(n_sampled_goal=4, goal_selection_strategy="future"),
                learning_starts=1000, batch_size=512, train_freq=(200, "step"), gradient_steps=50,
                gamma=0.98, tau=0.05, learning_rate=1e-3, ent_coef="auto_0.1", buffer_size=1_000_000,
                policy_kwargs=dict(net_arch=[256, 256]), device="cpu", seed=seed, verbose=0)
    curve: list[tuple[int, float, float]] = []

    def evaluate() -> float:
        ok = []
        for episode in range(EVAL_EPISODES):
            obs, _ = eval_env.reset(seed=100_000 + episode)
            for _ in range(50):
                obs, _, _, _, info = eval_env.step(model.predict(obs, deterministic=True)[0])
            ok.append(bool(info["is_success"]))
        return float(np.mean(ok))

    class EvalEvery(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.train_s, self.last = 0.0, time.perf_counter()

        def _on_step(self) -> bool:
            if self.num_timesteps % eval_every == 0:
                self.train_s += time.perf_counter() - self.last
                success = evaluate()
                curve.append((self.num_timesteps, self.train_s, success))
                print(f"  sb3   {self.num_timesteps:7d} steps  {self.train_s:7.0f} s  success {success:.2f}", flush=True)
                self.last = time.perf_counter()
            return True

    model.learn(steps, callback=EvalEvery())
    return curve


def time_to_target(curve: list[tuple[int, float, float]]) -> str:
    for steps, wall, success in curve:
        if success >= TARGET:
            return f"{wall:.0f} s ({steps} steps)"
    return "not reached"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=200_000)
    p.add_argument("--eval-every", type=int, default=10_000)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--only", choices=("ours", "sb3"))
    args = p.parse_args(argv)
    curves = {}
    for name, fn in (("ours", run_ours), ("sb3", run_sb3)):
        if args.only in (None, name):
            print(f"[{name}] FetchPush, {args.steps} env steps", flush=True)
            curves[name] = fn(args.steps, args.eval_every, args.seed)
    print(f"\nwall time (training, without evaluation) to {TARGET:.0%} success:")
    for name, curve in curves.items():
        print(f"  {name:5s} {time_to_target(curve):>24s}   total {curve[-1][1]:.0f} s, final {curve[-1][2]:.2f}")
    if len(curves) == 2:
        o, s = (next((w for _, w, x in c if x >= TARGET), None) for c in (curves["ours"], curves["sb3"]))
        if o and s:
            print(f"  ratio sb3 / ours: {s / o:.2f}x")
        elif o:
            print("  the peer did not reach it within the budget")
    return 0


if __name__ == "__main__":
    sys.exit(main())
