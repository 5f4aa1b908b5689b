#!/usr/bin/env python3
"""Figures (PNG) of a Kessler evaluation or training folder.

An evaluation folder (episodes.csv, missions.json from `kessler eval`): debris visited per test
case for each strategy, the distribution per strategy, a mission timeline and a 3-D view of one
mission; with bounds.csv (`kessler eval --bounds`) each strategy per case against the best known
mission and the upper bound. A bounds folder (bounds.csv from `kessler bound`): the best known
mission and the bounds per case. A training run folder (progress.csv, validation.csv from `kessler train`): the training
curve, episodic return and debris visited with exponential smoothing (alpha = 0.99, as in the
paper), and the validation evaluations. A sweep folder (sweep.csv from `kessler sweep`): each
metric against each swept key, one line per strategy (the mean over the other keys' values).

Usage: report.py DIR
"""
import csv
import json
import math
import os
import sys
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def save(fig, path):
    """Atomic PNG write: temporary file in the same folder, then rename."""
    fd, tmp = tempfile.mkstemp(suffix=".png", dir=os.path.dirname(path) or ".")
    os.close(fd)
    fig.savefig(tmp, dpi=110, bbox_inches="tight")
    os.replace(tmp, path)
    plt.close(fig)
    print("wrote", path)


def load_episodes(d):
    path = os.path.join(d, "episodes.csv")
    if not os.path.exists(path):
        sys.exit(f"report: {path} not found (run kessler eval --out {d} first)")
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def per_case(rows):
    out = {}
    for r in rows:
        out.setdefault(r["strategy"], {}).setdefault(int(r["case"]), []).append(int(r["debris_visited"]))
    return out


# The paper's figure of debris visited per strategy: its four modes in the order of its Table I,
# RL-RL in blue (the text names that colour; the others follow matplotlib's default cycle, which
# the paper's figure uses), then the planners beyond the paper.
STRATEGY_STYLE = [
    ("rl-rl", "RL-RL", "tab:blue"),
    ("rl-greedy", "RL + Greedy CA", "tab:orange"),
    ("greedy-rl", "Greedy + RL CA", "tab:green"),
    ("greedy-greedy", "Greedy + Greedy", "tab:red"),
    ("mcts", "MCTS", "tab:purple"),
    ("rl-mcts", "RL-guided MCTS", "tab:pink"),
    ("beam", "Beam", "tab:brown"),
    ("random", "Random", "tab:gray"),
]


def ordered(pc):
    """(strategy, label, colour) in the paper's legend order, then any other strategy."""
    known = [(s, label, c) for s, label, c in STRATEGY_STYLE if s in pc]
    rest = [(s, s, None) for s in pc if s not in {k for k, _, _ in STRATEGY_STYLE}]
    return known + rest


def fig_cases(pc, d):
    fig, ax = plt.subplots(figsize=(11, 4.5))
    for s, label, colour in ordered(pc):
        cases = pc[s]
        ks = sorted(cases)
        ax.plot(ks, [np.mean(cases[k]) for k in ks], marker="o", ms=3, lw=1, label=label, color=colour)
    ax.set_xlabel("test case")
    ax.set_ylabel("debris visited (mean over trials)")
    ax.set_title("Debris Visited per Strategy (AVG)")
    ax.legend()
    ax.grid(alpha=0.3)
    save(fig, os.path.join(d, "debris_per_case.png"))


def fig_distribution(pc, d):
    fig, ax = plt.subplots(figsize=(7, 4.5))
    order = ordered(pc)
    data = [[v for vs in pc[s].values() for v in vs] for s, _, _ in order]
    ax.boxplot(data, labels=[label for _, label, _ in order], showmeans=True)
    ax.set_ylabel("debris visited per episode")
    ax.set_title("Distribution per strategy")
    ax.grid(alpha=0.3, axis="y")
    save(fig, os.path.join(d, "distribution.png"))


def fig_timeline(m, d):
    tr = [e for e in m["trace"] if e["executed"]]
    if not tr:
        return
    t = [0.0] + [e["time_after_h"] for e in tr]
    f = [1.0] + [e["fuel_after"] for e in tr]
    fig, ax = plt.subplots(figsize=(11, 4.5))
    ax.step(t, f, where="post", color="k", lw=1.2)
    colours = {"REFUEL": "tab:green", "CA": "tab:orange", "DEBRIS": "tab:blue"}
    for e in tr:
        kind = "REFUEL" if e["label"] == "REFUEL" else ("CA" if e["label"].startswith("CA_") else "DEBRIS")
        ax.axvline(e["time_after_h"], color=colours[kind], alpha=0.35, lw=1)
        ax.text(e["time_after_h"], 1.02, e["label"].replace("DEBRIS_", "D"), rotation=90, fontsize=7,
                color=colours[kind], va="bottom", ha="center")
    ax.set_xlabel("mission time [h]")
    ax.set_ylabel("fuel fraction")
    ax.set_ylim(0, 1.25)
    ax.set_title(f"Mission timeline: {m['strategy']}, case {m['case']} trial {m['trial']} ({m['reason']})")
    save(fig, os.path.join(d, f"timeline_{m['strategy']}.png"))


def fig_3d(m, d):
    fig = plt.figure(figsize=(7, 7))
    ax = fig.add_subplot(projection="3d")
    u = np.linspace(0, 2 * math.pi, 120)
    for o in m["debris_orbits"]:
        a, i, raan = o["a"], o["i"], o["raan"]
        p = np.array([math.cos(raan), math.sin(raan), 0.0])
        q = np.array([-math.sin(raan) * math.cos(i), math.cos(raan) * math.cos(i), math.sin(i)])
        xyz = a * (np.outer(np.cos(u), p) + np.outer(np.sin(u), q))
        ax.plot(*xyz.T, color="tab:blue" if o["visited"] else "0.7", lw=0.6, alpha=0.8 if o["visited"] else 0.3)
    for arc in m["arcs"]:
        a = np.array(arc)
        if len(a):
            ax.plot(*a.T, color="tab:red", lw=1.5)
    r = 6378.137
    uu, vv = np.mgrid[0:2 * np.pi:30j, 0:np.pi:15j]
    ax.plot_wireframe(r * np.cos(uu) * np.sin(vv), r * np.sin(uu) * np.sin(vv), r * np.cos(vv), color="0.85", lw=0.3)
    lim = 7500
    ax.set_xlim(-lim, lim); ax.set_ylim(-lim, lim); ax.set_zlim(-lim, lim)
    ax.set_xlabel("x [km]"); ax.set_ylabel("y [km]"); ax.set_zlabel("z [km]")
    ax.set_title(f"{m['strategy']}: debris orbits (visited in blue) and transfer arcs (red)")
    save(fig, os.path.join(d, f"orbits3d_{m['strategy']}.png"))


def smooth(values, alpha=0.99):
    """Exponential moving average s_k = alpha s_(k-1) + (1 - alpha) x_k, started at x_0; gaps
    (updates without a finished episode) keep the previous value."""
    out, s = [], None
    for x in values:
        if x is not None and math.isfinite(x):
            s = x if s is None else alpha * s + (1 - alpha) * x
        out.append(float("nan") if s is None else s)
    return out


def fig_training(d):
    with open(os.path.join(d, "progress.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        sys.exit(f"report: {d}/progress.csv has no updates yet")

    def col(name):
        return [float(r[name]) if r.get(name) not in (None, "") else None for r in rows]

    steps = np.array([float(r["global_step"]) for r in rows])
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2))
    for ax, name, label in ((axes[0], "charts/episodic_return", "episodic return"),
                            (axes[1], "charts/debris_visited", "debris visited per episode")):
        raw = col(name)
        ax.plot(steps, [np.nan if x is None else x for x in raw], color="0.8", lw=0.6, label="per update")
        # the paper's figure: the smoothed curve in red over the raw signal
        ax.plot(steps, smooth(raw), color="tab:red", lw=1.8, label="smoothed (alpha = 0.99)")
        ax.set_xlabel("environment steps")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    vp = os.path.join(d, "validation.csv")
    if os.path.exists(vp):
        with open(vp, newline="") as f:
            val = list(csv.DictReader(f))
        if val:
            axes[1].plot([float(r["global_step"]) for r in val], [float(r["eval/debris_visited"]) for r in val],
                         "o-", color="tab:blue", ms=3, lw=1, label="validation (greedy policy)")
    for ax in axes:
        ax.legend(loc="lower right", fontsize=8)
    fig.suptitle("Masked PPO training")
    save(fig, os.path.join(d, "training_curve.png"))


def fig_expert(d):
    """Expert iteration per round (expert.csv): the searched self-play's debris, the validation of
    rl-rl and rl-mcts, and the value network's error on the validation episodes."""
    with open(os.path.join(d, "expert.csv"), newline="") as f:
        rows = list(csv.DictReader(f))

    def col(name):
        return [float(r[name]) if r.get(name) not in (None, "") else np.nan for r in rows]

    rounds = [int(r["round"]) for r in rows]
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2))
    ax = axes[0]
    ax.plot(rounds, col("expert/debris_visited"), "s-", color="tab:purple", ms=4, label="self-play search")
    ax.plot(rounds, col("eval/rl_mcts"), "o-", color="tab:pink", ms=4, label="validation rl-mcts")
    ax.plot(rounds, col("eval/rl_rl"), "o-", color="tab:blue", ms=4, label="validation rl-rl")
    ax.set_xlabel("round (0: the initial network)")
    ax.set_ylabel("debris visited per episode")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    ax = axes[1]
    ax.plot(rounds, col("eval/value_mae"), "o-", color="tab:red", ms=4, label="value error on validation [visits]")
    ax.plot(rounds, col("charts/agreement"), "s-", color="tab:green", ms=4, label="policy agrees with search (share)")
    ax.set_xlabel("round")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    fig.suptitle("Expert iteration")
    save(fig, os.path.join(d, "expert_curve.png"))


def load_bounds_rows(path):
    with open(path, newline="") as f:
        return {int(r["case"]): r for r in csv.DictReader(f)}


def fig_bounds(rows, d, pc=None):
    """Debris per case: each strategy's mean (if any) against the best known mission, the
    hazard-free bound and the upper bound for every trial (kessler bound)."""
    ks = sorted(rows)
    fig, ax = plt.subplots(figsize=(11, 4.5))
    ax.fill_between(ks, [int(rows[k]["best_known"]) for k in ks], [int(rows[k]["upper_bound"]) for k in ks],
                    step="mid", color="0.85", label="between best known and upper bound")
    ax.step(ks, [int(rows[k]["upper_bound"]) for k in ks], where="mid", color="k", lw=1.2,
            label="upper bound (every trial)")
    ax.step(ks, [int(rows[k]["hazard_free_bound"]) for k in ks], where="mid", color="k", lw=1, ls="--",
            label="hazard-free bound")
    ax.step(ks, [int(rows[k]["best_known"]) for k in ks], where="mid", color="tab:red", lw=1.5,
            label="best known (hazard-free)")
    for s, label, colour in ordered(pc or {}):
        cases = pc[s]
        cs = [k for k in ks if k in cases]
        ax.plot(cs, [np.mean(cases[k]) for k in cs], marker="o", ms=3, lw=0.8, label=label, color=colour)
    ax.set_xlabel("test case")
    ax.set_ylabel("debris visited")
    ax.set_title("Debris visited per test case against the best known mission and the proven bounds")
    ax.legend(fontsize=8, ncol=2)
    ax.grid(alpha=0.3)
    save(fig, os.path.join(d, "bounds.png"))


SWEEP_METRICS = [("avg_debris", "debris visited"), ("mean_refuels", "refuels"),
                 ("mean_total_dv_kms", "total dv [km/s]"), ("mean_mission_time_h", "mission time [h]")]


def fig_sweep(d):
    """Each metric against each swept key: one panel per (metric, key), one line per strategy,
    each point the mean over the points that share that key's value."""
    with open(os.path.join(d, "sweep.csv")) as f:
        reader = csv.reader(f)
        header = next(reader)
        rows = [dict(zip(header, r)) for r in reader]
    keys = header[1:header.index("strategy")]
    if not rows or not keys:
        return
    strategies = list(dict.fromkeys(r["strategy"] for r in rows))

    def as_number(v):
        try:
            return float(v)
        except ValueError:
            return None

    fig, axes = plt.subplots(len(SWEEP_METRICS), len(keys), figsize=(4.2 * len(keys), 2.8 * len(SWEEP_METRICS)),
                             squeeze=False)
    for col, key in enumerate(keys):
        values = list(dict.fromkeys(r[key] for r in rows))
        numeric = all(as_number(v) is not None for v in values)
        if numeric:
            values.sort(key=float)
        xs = [float(v) for v in values] if numeric else list(range(len(values)))
        for row, (metric, label) in enumerate(SWEEP_METRICS):
            ax = axes[row][col]
            for s in strategies:
                ys = []
                for v in values:
                    sel = [float(r[metric]) for r in rows if r["strategy"] == s and r[key] == v]
                    ys.append(sum(sel) / len(sel) if sel else math.nan)
                ax.plot(xs, ys, marker="o", label=s)
            if not numeric:
                ax.set_xticks(xs)
                ax.set_xticklabels(values, rotation=20)
            if row == len(SWEEP_METRICS) - 1:
                ax.set_xlabel(key)
            if col == 0:
                ax.set_ylabel(label)
            ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=8)
    fig.suptitle("kessler sweep: each metric against each key (mean over the other keys)")
    save(fig, os.path.join(d, "sweep.png"))


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    d = sys.argv[1]
    if os.path.exists(os.path.join(d, "sweep.csv")):
        fig_sweep(d)
        return
    training = not os.path.exists(os.path.join(d, "episodes.csv"))
    if training and os.path.exists(os.path.join(d, "expert.csv")):
        fig_expert(d)
        pp = os.path.join(d, "progress.csv")
        if not os.path.exists(pp) or sum(1 for _ in open(pp)) <= 1:
            return  # expert iteration alone: no PPO updates to draw
    if training and os.path.exists(os.path.join(d, "progress.csv")):
        fig_training(d)
        return
    bounds_only = os.path.join(d, "bounds.csv")
    if os.path.exists(bounds_only) and not os.path.exists(os.path.join(d, "episodes.csv")):
        fig_bounds(load_bounds_rows(bounds_only), d)
        return
    rows = load_episodes(d)
    pc = per_case(rows)
    fig_cases(pc, d)
    bp = os.path.join(d, "bounds.csv")
    if os.path.exists(bp):  # kessler eval --bounds copies the bounds of its cases here
        fig_bounds(load_bounds_rows(bp), d, pc)
    fig_distribution(pc, d)
    mp = os.path.join(d, "missions.json")
    if os.path.exists(mp):
        with open(mp) as f:
            for m in json.load(f):
                fig_timeline(m, d)
                fig_3d(m, d)


if __name__ == "__main__":
    main()
