"""Evaluation episodes of a trained policy, rendered offscreen with MuJoCo into a GIF (or MP4).

    gargaml experiment video runs/<run>/checkpoints/last.pt --task FetchPush --out push.gif
    gargaml experiment video experiments/<sweep>        # one video per task and method of a sweep

The episodes are the trainer's evaluation protocol: the deterministic policy
(tanh of the mean), goals from the evaluation zone (default `test`, zone D),
in-process FetchEnv, success = goal reached at the last step. Frames come from
`fetch_sim_node.sim.render.TableRenderer` (the camera that frames the table,
the goal drawn as the model's red marker), one per control step (25 Hz, the
env's dt of 0.04 s). GIFs are written by imageio's pillow plugin; `.mp4` by the
ffmpeg that imageio-ffmpeg (pinned) bundles.

Rendering needs an offscreen OpenGL: MUJOCO_GL=osmesa (libosmesa6) or egl.
Without one, `VideoOff` says so and why.
"""
from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np


class VideoOff(RuntimeError):
    """No offscreen OpenGL here: videos are off (the message says why and how to get them)."""


def ensure_gl() -> str:
    """Select a working MUJOCO_GL backend before mujoco is imported; VideoOff if there is none."""
    from fetch_sim_node.sim.offscreen_gl import explain_no_gl, probe_offscreen_gl
    if "mujoco" in sys.modules and os.environ.get("MUJOCO_GL"):
        return os.environ["MUJOCO_GL"]     # already chosen at import: try it in place
    backend, reasons = probe_offscreen_gl()
    if backend is None:
        raise VideoOff(f"videos are off: {explain_no_gl(reasons)}")
    if "mujoco" in sys.modules and os.environ.get("MUJOCO_GL") != backend:
        raise VideoOff(f"videos are off in this process: mujoco was imported before MUJOCO_GL was set; "
                       f"run with MUJOCO_GL={backend}")
    os.environ["MUJOCO_GL"] = backend
    os.environ.setdefault("PYOPENGL_PLATFORM", backend)
    return backend


def render_episodes(checkpoint: str | Path, out: str | Path, task: str | None = None, episodes: int = 2,
                    seed: int = 0, goal_split: str = "test", width: int = 320, height: int = 240,
                    fps: float = 25.0) -> dict:
    """Run `episodes` deterministic episodes of the checkpoint's policy on `task` and write them to
    `out` (.gif or .mp4); returns {path, task, frames, success, seconds, render_fps}."""
    backend = ensure_gl()
    from ..core import load_policy
    from fetch_sim_node.sim import FetchEnv
    from fetch_sim_node.sim.render import TableRenderer

    default_task, policy = load_policy(checkpoint, FetchEnv.goal_size, FetchEnv.action_size)
    task = task or default_task
    env = FetchEnv(task, goal_split=goal_split)
    t0 = time.perf_counter()
    try:
        renderer = TableRenderer(env, width, height)
    except Exception as e:  # noqa: BLE001 - the probe passed, yet this process cannot render
        raise VideoOff(f"videos are off: MUJOCO_GL={backend} failed in this process ({e!r})") from None
    with renderer:
        frames, successes, render_s = _play_episodes(env, policy, renderer, episodes, seed, hold=int(fps // 2))
    out = Path(out)
    _write_video(out, frames, fps)
    n_rendered = episodes * (env.max_episode_steps + 1)
    return {"path": str(out), "task": task, "checkpoint": str(checkpoint), "episodes": episodes,
            "frames": len(frames), "success": successes, "seconds": round(time.perf_counter() - t0, 2),
            "render_fps": round(n_rendered / render_s, 1) if render_s > 0 else None, "backend": backend,
            "size": [width, height], "bytes": out.stat().st_size}


def _play_episodes(env, policy, renderer, episodes: int, seed: int, hold: int) -> tuple[list, list[bool], float]:
    """Episodes seeded seed, seed+1, ...: every step's frame (height, width, 3) and the last one
    `hold` times more; returns (frames, success of each episode, seconds spent rendering)."""
    frames, successes = [], []
    render_s = 0.0
    for k in range(episodes):
        obs = env.reset(seed=seed + k)
        success = False
        for _ in range(env.max_episode_steps):
            t = time.perf_counter()
            frames.append(renderer.render(env))
            render_s += time.perf_counter() - t
            action = policy(np.asarray(obs["observation"], np.float32), obs["desired_goal"])
            obs, _, success = env.step(action)
        t = time.perf_counter()
        last = renderer.render(env)
        render_s += time.perf_counter() - t
        frames += [last] * hold
        successes.append(bool(success))
    return frames, successes, render_s


def _write_video(out: Path, frames: list, fps: float) -> None:
    """GIF or, by the suffix, a video ffmpeg writes (MP4: H.264)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    import imageio.v3 as iio
    if out.suffix.lower() == ".gif":
        iio.imwrite(out, np.stack(frames), duration=1000.0 / fps, loop=0)
    else:  # H.264 (yuv420p) needs even sizes; ffmpeg's default 16-pixel blocks would rescale 120 -> 128
        iio.imwrite(out, np.stack(frames), fps=fps, macro_block_size=2)


def sweep_videos(sweep, out_dir: Path, episodes: int = 2, seed: int = 0) -> list[dict]:
    """One video per (figure, task, method) of a sweep: its lowest-seed finished run with a checkpoint."""
    chosen: dict[tuple, object] = {}
    for spec in sorted(sweep.runs.values(), key=lambda s: s.seed):
        if not sweep.has_checkpoint(spec.name):
            continue
        for curve in spec.curves:
            if spec.role == "pretrain":
                key = ("pretrain", curve.panel, curve.method)
            else:
                key = (curve.figure, curve.panel, curve.method)
            chosen.setdefault(key, (spec, curve.panel))
    made = []
    for (figure, panel, method), (spec, task) in chosen.items():
        path = out_dir / f"{spec.name}-{task.removeprefix('Fetch')}.gif"
        info = render_episodes(sweep.checkpoint(spec.name), path, task=task, episodes=episodes, seed=seed,
                               goal_split=spec.eval_split or "test")
        info.update(run=spec.name, figure=figure, method=method)
        made.append(info)
    return made
