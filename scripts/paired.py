#!/usr/bin/env python3
"""Paired comparison of two strategies on the same test cases (common random numbers).

    scripts/paired.py A.csv:STRATEGY B.csv:STRATEGY [--per-case]

Each argument is an episodes.csv of `kessler eval` and a strategy in it. Episodes are paired by
(case, trial), which share their scenario and hazard seeds; the per-case means of the paired
differences give the counts of better / worse / equal cases and a paired t statistic over the cases.
With --per-case it also prints the distribution of the per-case ratios mean_a / mean_b (the
quantiles over the cases, and how many cases reach 1.0, 1.3 and 1.58, the paper's Table I ratio)
and one line per case.
"""
import csv
import math
import signal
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
    sums = defaultdict(lambda: [0, 0])
    for k in common:
        per_case[k[0]].append(a[k][0] - b[k][0])
        sums[k[0]][0] += a[k][0]
        sums[k[0]][1] += b[k][0]
    d = [sum(v) / len(v) for v in per_case.values()]
    n = len(d)
    mean = sum(d) / n
    sd = math.sqrt(sum((x - mean) ** 2 for x in d) / (n - 1)) if n > 1 else 0.0
    t = mean / (sd / math.sqrt(n)) if sd > 0 else float("inf") if mean else 0.0
    ma = sum(a[k][0] for k in common) / len(common)
    mb = sum(b[k][0] for k in common) / len(common)
    return {"episodes": len(common), "cases": n, "mean_a": ma, "mean_b": mb, "diff": mean, "ratio": ma / mb if mb else float("nan"),
            "better": sum(x > 0 for x in d), "worse": sum(x < 0 for x in d), "equal": sum(x == 0 for x in d), "t": t,
            "case_means": {c: (sa / len(per_case[c]), sb / len(per_case[c])) for c, (sa, sb) in sorted(sums.items())}}


def quantile(xs, q):
    """Linear interpolation between order statistics (numpy's default method)."""
    xs = sorted(xs)
    pos = q * (len(xs) - 1)
    lo = math.floor(pos)
    hi = min(lo + 1, len(xs) - 1)
    return xs[lo] + (pos - lo) * (xs[hi] - xs[lo])


def print_per_case(na, nb, r):
    ratios = {c: ma / mb for c, (ma, mb) in r["case_means"].items() if mb > 0}
    skipped = len(r["case_means"]) - len(ratios)
    xs = list(ratios.values())
    qs = ", ".join(f"{name} {quantile(xs, q):.3f}" for name, q in (("min", 0), ("q25", 0.25), ("median", 0.5), ("q75", 0.75), ("max", 1)))
    reach = ", ".join(f">= {t}: {sum(x >= t for x in xs)}" for t in (1.0, 1.3, 1.58))
    print(f"per-case ratio {na} / {nb} over {len(xs)} cases: {qs}; cases {reach}" + (f" ({skipped} cases with {nb} at 0 left out)" if skipped else ""))
    for c, (ma, mb) in r["case_means"].items():
        print(f"case {c}: {ma:.2f} vs {mb:.2f}" + (f" ratio {ma / mb:.3f}" if mb > 0 else ""))


def main(argv):
    per_case = "--per-case" in argv[1:]
    argv = [x for x in argv if x != "--per-case"]
    if len(argv) != 3:
        raise SystemExit(__doc__)
    (na, a), (nb, b) = load(argv[1]), load(argv[2])
    r = compare(a, b)
    print(f"{na} vs {nb}: {r['episodes']} paired episodes over {r['cases']} cases; mean {r['mean_a']:.2f} vs {r['mean_b']:.2f} "
          f"(ratio {r['ratio']:.3f}); paired difference {r['diff']:+.2f} per episode; cases better {r['better']}, "
          f"worse {r['worse']}, equal {r['equal']}; t = {r['t']:.1f}")
    if per_case:
        print_per_case(na, nb, r)


if __name__ == "__main__":
    signal.signal(signal.SIGPIPE, signal.SIG_DFL)  # quiet under `| head`
    main(sys.argv)
