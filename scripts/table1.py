#!/usr/bin/env python3
"""The paper's Table I form from an evaluation's episodes.csv: per strategy, the average, max and
min debris visited over the trials of one example test case, beside the average over all cases.

Usage: table1.py DIR/episodes.csv [CASE]   (CASE defaults to 0)
"""
import csv
import sys

ORDER = ["rl-rl", "rl-greedy", "greedy-rl", "greedy-greedy", "mcts", "rl-mcts", "rl-beam", "beam", "random"]
LABEL = {"rl-rl": "RL all", "rl-greedy": "RL + Greedy CA", "greedy-rl": "Greedy + RL CA",
         "greedy-greedy": "Greedy + Greedy", "mcts": "MCTS", "rl-mcts": "RL-guided MCTS",
         "rl-beam": "RL-completed beam", "beam": "Beam",
         "random": "Random"}


def main():
    if len(sys.argv) not in (2, 3):
        sys.exit(__doc__)
    case = int(sys.argv[2]) if len(sys.argv) == 3 else 0
    by = {}
    with open(sys.argv[1], newline="") as f:
        for r in csv.DictReader(f):
            by.setdefault(r["strategy"], []).append((int(r["case"]), int(r["debris_visited"])))
    if not by:
        sys.exit(f"table1: {sys.argv[1]} has no episodes")
    names = [s for s in ORDER if s in by] + sorted(s for s in by if s not in ORDER)
    print(f"| evaluation type | average (case {case}) | max | min | trials | average over all cases |")
    print("|---|---|---|---|---|---|")
    for s in names:
        one = [v for c, v in by[s] if c == case]
        if not one:
            sys.exit(f"table1: strategy {s} has no episode of case {case}")
        allv = [v for _, v in by[s]]
        print(f"| {LABEL.get(s, s)} | {sum(one) / len(one):.1f} | {max(one)} | {min(one)} | {len(one)} | "
              f"{sum(allv) / len(allv):.2f} |")


if __name__ == "__main__":
    main()
