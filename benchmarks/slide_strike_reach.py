"""How far one strike can slide the FetchSlide puck, and which goals lie beyond it.

    python benchmarks/slide_strike_reach.py [--episodes 1500]

1. Strikes at full action speed: the gripper is brought to rest at push height
   `runway` metres behind the puck's centre (on the line to the strike direction),
   then moves at action 1.0 along that direction for `steps` steps, then stops. The
   puck's travel after 100 env steps is printed for each runway, step count and
   direction (0 degrees = +x, away from the robot; -30 = into zone D's side).
2. The distance from the puck's start to the goal over `--episodes` resets of each
   goal split, and the fraction of goals further than the longest strike of (1)
   plus the 5 cm success radius: goals no single strike can reach.

Written because FetchSlide policies fail mostly by undershooting far goals
(`eval_zones.py`); this separates a physical limit of single strikes from a
learning one.
"""
from __future__ import annotations

import argparse
import sys

import numpy as np

from fetch_sim_node.sim import scripted
from fetch_sim_node.sim.env import FetchEnv
from fetch_sim_node.sim.reward import DISTANCE_THRESHOLD as SUCCESS_RADIUS_M
RUNWAYS_M = (0.05, 0.06, 0.07, 0.08, 0.10)
STEPS = (1, 2, 3, 4)
ANGLES_DEG = (0.0, -30.0, 30.0)


def strike_travel(env: FetchEnv, runway: float, steps: int, angle_deg: float, seed: int = 0) -> float:
    """Puck travel (m, x-y) of one full-speed strike from `runway` behind it, after 100 env steps."""
    obs = env.reset(seed=seed)
    obj0 = obs["observation"][3:6].copy()
    u = np.array([np.cos(np.radians(angle_deg)), np.sin(np.radians(angle_deg))])
    push_z, safe_z = obj0[2] - 0.005, obj0[2] + 0.07
    behind = obj0[:2] - u * runway
    struck = 0
    for _ in range(100):
        o = obs["observation"]
        grip, obj = o[:3], o[3:6]
        ready = np.linalg.norm(behind - grip[:2]) < 0.005 and abs(grip[2] - push_z) < 0.005
        if struck == 0 and not ready:
            rel = grip[:2] - obj[:2]
            action = scripted._approach(grip, behind, rel, float(rel @ u), push_z, safe_z, lower_within=0.01)
        else:
            action = np.zeros(4)
            if struck < steps:
                action[:2] = u
                struck += 1
        obs = env.step(action)[0]
    return float(np.linalg.norm(obs["observation"][3:5] - obj0[:2]))


def goal_distances(split: str, episodes: int) -> np.ndarray:
    """[episodes] x-y distance from the puck's start to the goal over fresh resets of `split`."""
    env = FetchEnv("FetchSlide", goal_split=split)
    out = np.empty(episodes)
    for i in range(episodes):
        obs = env.reset(seed=i)
        out[i] = np.linalg.norm(obs["desired_goal"][:2] - obs["observation"][3:5])
    env.close()
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=1500, help="resets per goal split in section 2")
    args = p.parse_args(argv)

    env = FetchEnv("FetchSlide", goal_split="all")
    print("[1] puck travel (m) of a full-speed strike: runway (m) x strike steps, per direction")
    longest = {}
    for angle in ANGLES_DEG:
        print(f"  direction {angle:+.0f} deg   " + " ".join(f"{n:>6d} st" for n in STEPS))
        for runway in RUNWAYS_M:
            travel = [strike_travel(env, runway, n, angle) for n in STEPS]
            longest[angle] = max(longest.get(angle, 0.0), *travel)
            print(f"    runway {runway:.2f}        " + " ".join(f"{t:9.3f}" for t in travel))
    env.close()
    reach = max(longest.values())
    print(f"  longest strike: {reach:.3f} m ("
          + ", ".join(f"{a:+.0f} deg {t:.3f}" for a, t in longest.items()) + ")")

    print(f"\n[2] puck-to-goal distance over {args.episodes} resets per split; beyond {reach:.3f} + "
          f"{SUCCESS_RADIUS_M} m no single strike reaches")
    for split in ("train", "test"):
        d = goal_distances(split, args.episodes)
        beyond = (d > reach + SUCCESS_RADIUS_M).mean()
        print(f"  {split:5s} median {np.median(d):.3f} m, 90th pct {np.percentile(d, 90):.3f} m, "
              f"> {reach:.2f} m: {(d > reach).mean():.1%}, out of one strike's reach: {beyond:.1%}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
