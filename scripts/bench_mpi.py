#!/usr/bin/env python3
"""Kessler on Open MPI against one process, measured in the same run (docs/cluster.md):

1. evaluation: `kessler eval --jobs 1`, `--jobs 2` and `mpirun -np 2 ... --jobs 1` (wall times, and
   the CSVs compared without decision times);
2. training: steps/s of 1 rank x 1 thread, 1 rank x 2 threads and 2 ranks x 1 thread (the paper's
   network and hyperparameters, no validation);
3. sweep: 27 points x 2 strategies x 20 cases x 2 trials as `kessler sweep` against the same points
   evaluated one by one (`kessler eval --config POINT` each), both with --jobs 2;

and the serial fraction (Amdahl) each 1 -> 2 measurement implies. Writes bench.json and bench.md
into --out. Run it on an otherwise idle machine:

    python3 scripts/bench_mpi.py --out docs/results/cluster
"""
import argparse
import csv
import itertools
import json
import os
import pathlib
import re
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
MPIRUN = ["bash", str(ROOT / "scripts" / "mpirun.sh")]


def timed(cmd):
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        sys.exit(f"bench_mpi: {' '.join(cmd)} failed:\n{p.stderr}{p.stdout}")
    return wall, p


def table(path, drop):
    rows = list(csv.reader(open(path)))
    keep = [i for i, c in enumerate(rows[0]) if c not in drop]
    return [[r[i] for i in keep] for r in rows]


def serial_fraction(t1, t2):
    """Amdahl's serial fraction f from the times on 1 and 2 workers: t2 / t1 = f + (1 - f) / 2."""
    return max(0.0, 2.0 * t2 / t1 - 1.0)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--kessler", default=str(ROOT / "build" / "kessler"))
    ap.add_argument("--out", default="results/bench-mpi")
    ap.add_argument("--eval-cases", type=int, default=20)
    ap.add_argument("--train-updates", type=int, default=10)
    args = ap.parse_args()
    k = args.kessler
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    work = pathlib.Path(tempfile.mkdtemp(prefix="kessler-bench-mpi-"))
    res = {"machine_cores": os.cpu_count()}
    try:
        # 1. evaluation
        ev = ["eval", "--strategies", "greedy-greedy,beam,mcts", "--cases", str(args.eval_cases), "--trials", "10",
              "--quiet"]
        t_j1, _ = timed([k] + ev + ["--jobs", "1", "--out", str(work / "e1")])
        t_j2, _ = timed([k] + ev + ["--jobs", "2", "--out", str(work / "e2")])
        t_r2, _ = timed(MPIRUN + ["2", k] + ev + ["--jobs", "1", "--out", str(work / "r2")])
        same = (table(work / "e2" / "episodes.csv", ["decision_ms"]) ==
                table(work / "r2" / "episodes.csv", ["decision_ms"]) and
                table(work / "e2" / "summary.csv", ["mean_decision_ms"]) ==
                table(work / "r2" / "summary.csv", ["mean_decision_ms"]))
        res["eval"] = {"command": " ".join(ev), "jobs1_s": t_j1, "jobs2_s": t_j2, "ranks2_s": t_r2,
                       "ranks2_over_jobs2": t_r2 / t_j2, "identical_csv": same,
                       "serial_fraction_ranks": serial_fraction(t_j1, t_r2)}
        # 2. training
        cfg = work / "train.toml"
        cfg.write_text("[ppo]\neval_every = 0\ncheckpoint_every = 1000\n")
        steps = str(2048 * args.train_updates)

        def sps(cmd):
            _, p = timed(cmd)
            m = re.search(r"in ([0-9.]+) s: ([0-9]+) steps/s", p.stdout)
            return float(m.group(2))

        tr = ["train", "--config", str(cfg), "--steps", steps, "--seed", "1", "--quiet"]
        s11 = sps([k] + tr + ["--threads", "1", "--out", str(work / "t11")])
        s12 = sps([k] + tr + ["--threads", "2", "--out", str(work / "t12")])
        s21 = sps(MPIRUN + ["2", k] + tr + ["--threads", "1", "--out", str(work / "t21")])
        res["train"] = {"steps": int(steps), "rank1_thread1_sps": s11, "rank1_threads2_sps": s12,
                        "ranks2_thread1_sps": s21, "ranks2_over_threads2": s21 / s12,
                        "serial_fraction_ranks": serial_fraction(1.0 / s11, 1.0 / s21)}
        # 3. sweep against its points one by one
        grid = {"budget.dv_max_kms": [2.0, 3.0, 4.0], "hazard.probability": [0.0, 0.33, 0.66],
                "scenario.n_debris": [25, 50, 100]}
        text = 'strategies = ["greedy-greedy", "beam"]\ncases = 20\ntrials = 2\n[grid]\n' + "".join(
            f'"{key}" = [{", ".join(map(str, v))}]\n' for key, v in grid.items())
        (work / "grid.toml").write_text(text)
        t_sweep, _ = timed([k, "sweep", "--grid", str(work / "grid.toml"), "--jobs", "2", "--quiet", "--out",
                            str(work / "sweep")])
        t_points = 0.0
        for n, values in enumerate(itertools.product(*grid.values())):
            sections = {}
            for key, v in zip(grid, values):
                sec, name = key.split(".")
                sections.setdefault(sec, []).append(f"{name} = {v}")
            pc = work / f"point{n}.toml"
            pc.write_text("".join(f"[{s}]\n" + "\n".join(lines) + "\n" for s, lines in sections.items()))
            t, _ = timed([k, "eval", "--config", str(pc), "--strategies", "greedy-greedy,beam", "--cases", "20",
                          "--trials", "2", "--jobs", "2", "--quiet", "--out", str(work / f"p{n}")])
            t_points += t
        t_sweep_r2, _ = timed(MPIRUN + ["2", k, "sweep", "--grid", str(work / "grid.toml"), "--jobs", "1",
                                        "--quiet", "--out", str(work / "sweep-r2")])
        res["sweep"] = {"points": 27, "strategies": 2, "cases": 20, "trials": 2, "sweep_s": t_sweep,
                        "points_one_by_one_s": t_points, "sweep_over_points": t_sweep / t_points,
                        "sweep_ranks2_s": t_sweep_r2,
                        "identical_ranks2": table(work / "sweep" / "sweep.csv", ["mean_decision_ms"]) ==
                        table(work / "sweep-r2" / "sweep.csv", ["mean_decision_ms"])}
    finally:
        shutil.rmtree(work, ignore_errors=True)
    (out / "bench.json").write_text(json.dumps(res, indent=2) + "\n")
    e, t, s = res["eval"], res["train"], res["sweep"]
    md = f"""# Kessler on Open MPI: 1 against 2 ranks ({res['machine_cores']} cores)

`python3 scripts/bench_mpi.py --out {args.out}`

| measurement | one process | MPI | ratio | target |
|---|---|---|---|---|
| eval ({e['command']}), wall [s] | --jobs 2: {e['jobs2_s']:.1f} | 2 ranks x 1 job: {e['ranks2_s']:.1f} | {e['ranks2_over_jobs2']:.3f} | <= 1.10, identical CSVs: {e['identical_csv']} |
| train ({t['steps']} steps, paper network), steps/s | 1 rank x 2 threads: {t['rank1_threads2_sps']:.0f} | 2 ranks x 1 thread: {t['ranks2_thread1_sps']:.0f} | {t['ranks2_over_threads2']:.3f} | >= 0.85 |
| sweep (27 points x 2 strategies x 20 cases x 2 trials), wall [s] | points one by one: {s['points_one_by_one_s']:.1f} | kessler sweep: {s['sweep_s']:.1f} | {s['sweep_over_points']:.3f} | <= 1.05 |

- eval on 1 job: {e['jobs1_s']:.1f} s; serial fraction from 1 job -> 2 ranks: {e['serial_fraction_ranks']:.3f}
- train on 1 rank x 1 thread: {t['rank1_thread1_sps']:.0f} steps/s; serial fraction from 1 -> 2 ranks: {t['serial_fraction_ranks']:.3f}
- sweep on 2 ranks x 1 job: {s['sweep_ranks2_s']:.1f} s, identical sweep.csv: {s['identical_ranks2']}
"""
    (out / "bench.md").write_text(md)
    print(md)


if __name__ == "__main__":
    main()
