#!/usr/bin/env python3
"""A random-policy run through the Python API: uniformly random valid actions on N scenario
seeds, printing the mean debris visited, hazards drawn, steps and termination reasons.

    PYTHONPATH=build/python /usr/bin/python3 scripts/random_policy.py --seeds 100 --preset paper
"""
import argparse
import collections

import numpy as np

import kessler


def run(preset: str, seeds: int, pick_seed: int = 0) -> dict:
    env = kessler.Env(preset=preset, seed=0)
    rng = np.random.default_rng(pick_seed)
    visited, hazards, steps, reasons = [], [], [], collections.Counter()
    for seed in range(seeds):
        env.reset(seed=seed)
        done, drawn, n, info = False, 0, 0, {}
        while not done:
            action = int(rng.choice(np.flatnonzero(env.action_masks())))
            _, _, terminated, truncated, info = env.step(action)
            drawn += bool(info["hazard"])
            n += 1
            done = terminated or truncated
        visited.append(sum(d["visited"] for d in env.debris_table()))
        hazards.append(drawn)
        steps.append(n)
        reasons[info["reason"]] += 1
    return {"episodes": seeds, "mean_debris": float(np.mean(visited)), "max_debris": int(max(visited)),
            "mean_hazards": float(np.mean(hazards)), "mean_steps": float(np.mean(steps)),
            "reasons": dict(reasons)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="paper")
    ap.add_argument("--seeds", type=int, default=100, help="scenario seeds 0 .. N-1")
    ap.add_argument("--pick-seed", type=int, default=0, help="seed of the random action choice")
    args = ap.parse_args()
    r = run(args.preset, args.seeds, args.pick_seed)
    print(f"random policy, {args.preset} preset, seeds 0-{args.seeds - 1}: mean debris {r['mean_debris']:.2f} "
          f"(max {r['max_debris']}), hazards per episode {r['mean_hazards']:.2f}, steps {r['mean_steps']:.2f}, "
          f"reasons {r['reasons']}")


if __name__ == "__main__":
    main()
