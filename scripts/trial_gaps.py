#!/usr/bin/env python3
"""Each strategy's episodes against their trial's bounds (kessler bound --trials).

    scripts/trial_gaps.py TRIALS.csv EPISODES.csv [EPISODES.csv ...]

TRIALS.csv is the trials.csv of `kessler bound --trials N` (or a bounds.csv of `kessler bound`:
then every trial of a case is compared with the case's best known and its bound for every
trial); each EPISODES.csv an episodes.csv of
`kessler eval` (or a record with its columns strategy, case, trial, hazard_seed, debris_visited).
Episodes are matched to a trial row by (case, trial) and must share its hazard seed; episodes of
trials without a row are left out. Prints per strategy the episodes matched, the mean debris, the
mean of the trials' best known and bound, both gaps, the episodes that beat their trial's best
known, and fails (exit 1) if any episode is above its trial's bound.
"""
import csv
import sys
from collections import defaultdict


def main(argv):
    if len(argv) < 3:
        raise SystemExit(__doc__)
    trials = {}
    per_case = False
    with open(argv[1], newline="") as f:
        for r in csv.DictReader(f):
            per_case = "trial" not in r
            key = (int(r["case"]), None if per_case else int(r["trial"]))
            trials[key] = (int(r["best_known"]), int(r["upper_bound"]), r.get("hazard_seed"))
    if not trials:
        raise SystemExit(f"trial_gaps.py: no rows in {argv[1]}")
    stats = defaultdict(lambda: [0, 0, 0, 0, 0, 0])  # episodes, debris, best, bound, above best, above bound
    for path in argv[2:]:
        with open(path, newline="") as f:
            for r in csv.DictReader(f):
                key = (int(r["case"]), None if per_case else int(r["trial"]))
                if key not in trials:
                    continue
                best, bound, hs = trials[key]
                if hs is not None and r["hazard_seed"] != hs:
                    raise SystemExit(f"trial_gaps.py: {path}: case {key[0]} trial {key[1]} has hazard seed "
                                     f"{r['hazard_seed']}, the trial row {hs}")
                d = int(r["debris_visited"])
                s = stats[r["strategy"]]
                s[0] += 1
                s[1] += d
                s[2] += best
                s[3] += bound
                s[4] += d > best
                s[5] += d > bound
    cases = len({c for c, _ in trials})
    what = "cases" if per_case else f"trials of {cases} cases"
    print(f"{len(trials)} {what}; mean best known {sum(v[0] for v in trials.values()) / len(trials):.2f},"
          f" mean bound {sum(v[1] for v in trials.values()) / len(trials):.2f}\n")
    print("| strategy | episodes | avg debris | best known (trial) | gap to best known | bound (trial) "
          "| gap to bound | episodes above the best known |")
    print("|---|---|---|---|---|---|---|---|")
    bad = 0
    for name, (n, d, b, u, ab, au) in stats.items():
        print(f"| {name} | {n} | {d / n:.2f} | {b / n:.2f} | {(b - d) / n:.2f} | {u / n:.2f} | {(u - d) / n:.2f} | {ab} |")
        bad += au
    if bad:
        print(f"\n{bad} episodes above their trial's bound: a bug", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
