#!/usr/bin/env python3
"""Paired comparison of two strategies on the same test cases (common random numbers).

    scripts/paired.py A.csv:STRATEGY B.csv:STRATEGY

Each argument is an episodes.csv of `kessler eval` and a strategy in it. Episodes are paired by
(case, trial), which share their scenario and hazard seeds; the per-case means of the paired
differences give the counts of better / worse / equal cases and a paired t statistic over the cases.
"""
import csv
import math
import sys
from collections import defaultdict


def load(arg):
    path, _, strategy = arg.rpartition(":")
    if not path:
        raise SystemExit(f"paired.py: '{arg}' must be FILE:STRATEGY")
    out = {}
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            if r["strategy"] == strategy:
                out[(int(r["case"]), int(r["trial"]))] = (int(r["debris_visited"]), r["hazard_seed"])
    if not out:
        raise SystemExit(f"paired.py: no episodes of '{strategy}' in {path}")
    return strategy, out


def compare(a, b):
    common = sorted(set(a) & set(b))
    if not common:
        raise SystemExit("paired.py: the two files share no (case, trial)")
    for k in common:
        if a[k][1] != b[k][1]:
            raise SystemExit(f"paired.py: case {k[0]} trial {k[1]} has different hazard seeds (not common random numbers)")
    per_case = defaultdict(list)
    for k in common:
        per_case[k[0]].append(a[k][0] - b[k][0])
    d = [sum(v) / len(v) for v in per_case.values()]
    n = len(d)
    mean = sum(d) / n
    sd = math.sqrt(sum((x - mean) ** 2 for x in d) / (n - 1)) if n > 1 else 0.0
    t = mean / (sd / math.sqrt(n)) if sd > 0 else float("inf") if mean else 0.0
    ma = sum(a[k][0] for k in common) / len(common)
    mb = sum(b[k][0] for k in common) / len(common)
    return {"episodes": len(common), "cases": n, "mean_a": ma, "mean_b": mb, "diff": mean, "ratio": ma / mb if mb else float("nan"),
            "better": sum(x > 0 for x in d), "worse": sum(x < 0 for x in d), "equal": sum(x == 0 for x in d), "t": t}


def main(argv):
    if len(argv) != 3:
        raise SystemExit(__doc__)
    (na, a), (nb, b) = load(argv[1]), load(argv[2])
    r = compare(a, b)
    print(f"{na} vs {nb}: {r['episodes']} paired episodes over {r['cases']} cases; mean {r['mean_a']:.2f} vs {r['mean_b']:.2f} "
          f"(ratio {r['ratio']:.3f}); paired difference {r['diff']:+.2f} per episode; cases better {r['better']}, "
          f"worse {r['worse']}, equal {r['equal']}; t = {r['t']:.1f}")


if __name__ == "__main__":
    main(sys.argv)
