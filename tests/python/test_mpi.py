"""Kessler on Open MPI (docs/cluster.md): 2-rank runs of eval, bound, sweep and train against
single-process runs with the same arguments, sweep resume and refusals, and a failing rank that
ends the whole run instead of hanging. Ranks are started with scripts/mpirun.sh (root, more ranks
than cores, no binding)."""
import csv
import os
import pathlib
import shutil
import signal
import subprocess
import time

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
MPIRUN = ["bash", str(ROOT / "scripts" / "mpirun.sh")]


def built_with_mpi(kessler_bin):
    p = subprocess.run([kessler_bin, "--version"], capture_output=True, text=True)
    return "(MPI)" in p.stdout


@pytest.fixture
def kessler(kessler_bin):
    if not shutil.which("mpirun"):
        pytest.skip("mpirun not installed (Debian: openmpi-bin)")
    if not built_with_mpi(kessler_bin):
        pytest.skip("kessler built without MPI (KESSLER_WITH_MPI=OFF)")
    return kessler_bin


def run(cmd, ok=True, timeout=300):
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    if ok:
        assert p.returncode == 0, p.stderr + p.stdout
    return p


def table(path, drop=()):
    rows = list(csv.reader(open(path)))
    keep = [i for i, c in enumerate(rows[0]) if c not in drop]
    return [[r[i] for i in keep] for r in rows]


def test_two_rank_eval_writes_the_single_process_files(kessler, tmp_path):
    args = ["eval", "--strategies", "greedy-greedy,beam,mcts,random", "--cases", "5", "--trials", "2",
            "--mcts-sims", "20", "--quiet"]
    run([kessler] + args + ["--jobs", "2", "--out", str(tmp_path / "one")])
    p = run(MPIRUN + ["2", kessler] + args + ["--jobs", "1", "--out", str(tmp_path / "two")])
    assert "2 ranks x 1 jobs" in (tmp_path / "two" / "summary.md").read_text()
    # the table is printed once (by the root), not once per rank
    assert p.stdout.count("| strategy |") == 1
    # identical files, decision times aside
    assert table(tmp_path / "one" / "episodes.csv", ["decision_ms"]) == \
        table(tmp_path / "two" / "episodes.csv", ["decision_ms"])
    assert table(tmp_path / "one" / "summary.csv", ["mean_decision_ms"]) == \
        table(tmp_path / "two" / "summary.csv", ["mean_decision_ms"])
    assert (tmp_path / "one" / "missions.json").read_text() == (tmp_path / "two" / "missions.json").read_text()
    assert len(table(tmp_path / "two" / "episodes.csv")) == 1 + 4 * 5 * 2


def test_two_rank_bound_writes_every_case_once(kessler, tmp_path):
    out = tmp_path / "b"
    run(MPIRUN + ["2", kessler, "bound", "--cases", "4", "--first-case", "30", "--time-limit", "1", "--jobs", "1",
                  "--quiet", "--out", str(out)])
    rows = list(csv.DictReader(open(out / "bounds.csv")))
    assert [int(r["case"]) for r in rows] == [30, 31, 32, 33]
    for r in rows:
        assert int(r["upper_bound"]) >= int(r["best_known"]) >= 1
    assert "2 ranks x 1 jobs" in (out / "bounds.md").read_text()
    # per trial: every (case, trial) once, the rows sent from the other rank intact (their missions replay
    # to the visits claimed, checked by kessler eval --bounds, which fails on an episode above its bound)
    run(MPIRUN + ["2", kessler, "bound", "--cases", "4", "--first-case", "30", "--trials", "2", "--time-limit", "2",
                  "--jobs", "1", "--quiet", "--out", str(out)])
    trials = list(csv.DictReader(open(out / "trials.csv")))
    assert [(int(r["case"]), int(r["trial"])) for r in trials] == [(c, t) for c in range(30, 34) for t in range(2)]
    for r in trials:
        assert int(r["upper_bound"]) >= int(r["best_known"]) >= 1 and r["actions"]


GRID = """strategies = ["greedy-greedy", "beam"]
cases = 3
trials = 2
[grid]
"hazard.probability" = [0.0, 0.66]
"budget.dv_max_kms" = [2.5, 3.0, 3.5]
"""


def test_sweep_over_two_ranks_equals_one_process_and_resumes(kessler, tmp_path):
    grid = tmp_path / "grid.toml"
    grid.write_text(GRID)
    one, two = tmp_path / "one", tmp_path / "two"
    run([kessler, "sweep", "--grid", str(grid), "--jobs", "2", "--quiet", "--out", str(one)])
    run(MPIRUN + ["2", kessler, "sweep", "--grid", str(grid), "--jobs", "1", "--quiet", "--out", str(two)])
    a = table(one / "sweep.csv", ["mean_decision_ms"])
    assert a == table(two / "sweep.csv", ["mean_decision_ms"])
    assert a[0][:4] == ["point", "budget.dv_max_kms", "hazard.probability", "strategy"]
    assert len(a) == 1 + 6 * 2
    # the points' values: the last key fastest
    assert [r[1:3] for r in a[1::2]] == [["2.5", "0.0"], ["2.5", "0.66"], ["3.0", "0.0"], ["3.0", "0.66"],
                                         ["3.5", "0.0"], ["3.5", "0.66"]]
    # more fuel never visits fewer debris on average here (a sanity check of the applied values)
    g = {(r[1], r[2]): float(r[7]) for r in a[1:] if r[3] == "greedy-greedy"}
    assert g[("3.5", "0.0")] >= g[("2.5", "0.0")]
    # kessler report draws each metric against each key
    run([kessler, "report", str(one)])
    assert (one / "sweep.png").stat().st_size > 10000
    # an interrupted sweep: points 3.. lost; the rerun keeps 0..2 and computes the rest
    for f in (one / "points").glob("000[345]*"):
        f.unlink()
    (one / "sweep.png").unlink()
    p = run([kessler, "sweep", "--grid", str(grid), "--jobs", "2", "--out", str(one)])
    assert "3 points kept" in p.stderr
    assert p.stderr.count("point ") >= 3 and "point 3/3" in p.stderr
    assert table(one / "sweep.csv", ["mean_decision_ms"]) == a
    # another grid into the same folder is refused, naming the difference
    grid2 = tmp_path / "grid2.toml"
    grid2.write_text(GRID.replace("cases = 3", "cases = 4"))
    p = run([kessler, "sweep", "--grid", str(grid2), "--out", str(one)], ok=False)
    assert p.returncode != 0 and "another grid" in p.stderr and "cases = 4" in p.stderr


@pytest.mark.parametrize("body,needle", [
    ('"hazard.probabilty" = [0.1]', "hazard.probabilty"),   # not a configuration key
    ('"hazard.probability" = ["often"]', "hazard.probability"),  # wrong type
    ('"budget.dv_max_kms" = []', "budget.dv_max_kms"),  # empty list
])
def test_bad_grids_are_refused_before_any_work(kessler_bin, tmp_path, body, needle):
    grid = tmp_path / "g.toml"
    grid.write_text('strategies = ["greedy-greedy"]\ncases = 2\ntrials = 1\n[grid]\n"scenario.n_debris" = [20, 30]\n'
                    + body + "\n")
    out = tmp_path / "s"
    p = run([kessler_bin, "sweep", "--grid", str(grid), "--out", str(out)], ok=False)
    assert p.returncode != 0
    assert needle in p.stderr and "g.toml" in p.stderr, p.stderr
    assert not out.exists()


def test_two_rank_training_ends_with_identical_weights_and_resumes(kessler, tmp_path):
    out = tmp_path / "t"
    base = ["train", "--seed", "5", "--threads", "1", "--quiet", "--out", str(out)]
    p = run(MPIRUN + ["2", kessler] + base + ["--steps", "4096"])
    assert "data-parallel on 2 MPI ranks" in p.stdout and "same weights" in p.stdout, p.stdout
    rows = list(csv.DictReader(open(out / "progress.csv")))
    assert [int(r["global_step"]) for r in rows] == [2048, 4096]  # global steps, written once
    # a 2-rank run is repeatable: the same seeds give the same updates
    again = tmp_path / "again"
    run(MPIRUN + ["2", kessler] + base[:-1] + [str(again), "--steps", "4096"])
    timing = ["charts/SPS", "time/env_s", "time/inference_s", "time/update_s"]
    assert table(out / "progress.csv", timing) == table(again / "progress.csv", timing)
    p = run(MPIRUN + ["2", kessler] + base + ["--steps", "6144", "--resume"])
    assert "same weights" in p.stdout
    assert [int(r["global_step"]) for r in csv.DictReader(open(out / "progress.csv"))] == [2048, 4096, 6144]


def test_one_rank_under_mpirun_is_the_run_without_it(kessler, tmp_path):
    args = ["train", "--seed", "2", "--threads", "1", "--quiet", "--steps", "4096"]
    run([kessler] + args + ["--out", str(tmp_path / "plain")])
    run(MPIRUN + ["1", kessler] + args + ["--out", str(tmp_path / "mpi")])
    timing = ["charts/SPS", "time/env_s", "time/inference_s", "time/update_s"]
    assert table(tmp_path / "plain" / "progress.csv", timing) == table(tmp_path / "mpi" / "progress.csv", timing)
    assert (tmp_path / "plain" / "validation.csv").read_text() == (tmp_path / "mpi" / "validation.csv").read_text()


def test_training_refuses_envs_that_do_not_split_over_the_ranks(kessler, tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[ppo]\nnum_envs = 3\nn_steps = 12\nminibatch = 6\n")
    p = run(MPIRUN + ["2", kessler, "train", "--config", str(cfg), "--steps", "12", "--quiet", "--out",
                      str(tmp_path / "t")], ok=False, timeout=60)
    assert p.returncode != 0
    assert "num_envs (3)" in p.stderr and "rank" in p.stderr, p.stderr


def test_an_error_on_the_root_ends_every_rank_with_its_message(kessler, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    p = run(MPIRUN + ["2", kessler, "eval", "--strategies", "greedy-greedy", "--cases", "2", "--trials", "1",
                      "--quiet", "--out", str(blocker)], ok=False, timeout=60)
    assert p.returncode != 0
    assert "rank 0 of 2" in p.stderr and "--out" in p.stderr, p.stderr


def test_a_killed_rank_stops_the_run_instead_of_hanging(kessler, tmp_path):
    # a long evaluation; rank 1 is killed after a second: mpirun must end the job (no hang)
    proc = subprocess.Popen(MPIRUN + ["2", kessler, "eval", "--strategies", "mcts", "--cases", "40", "--trials",
                                      "10", "--jobs", "1", "--quiet", "--out", str(tmp_path / "e")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        victim = None
        deadline = time.time() + 30
        while victim is None and time.time() < deadline:
            time.sleep(0.5)
            for pid in os.listdir("/proc"):
                if not pid.isdigit():
                    continue
                try:
                    env = open(f"/proc/{pid}/environ", "rb").read().split(b"\0")
                    cmd = open(f"/proc/{pid}/cmdline", "rb").read()
                except OSError:
                    continue
                if b"OMPI_COMM_WORLD_RANK=1" in env and str(tmp_path).encode() in cmd and b"kessler" in cmd:
                    victim = int(pid)
        assert victim, "rank 1 not found"
        time.sleep(1.0)
        os.kill(victim, signal.SIGKILL)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode != 0
    assert not (tmp_path / "e" / "episodes.csv").exists()  # nothing half-written


def test_expert_iteration_over_two_ranks_is_the_single_process_run(kessler, tmp_path):
    # the searched episodes are spread over the ranks; the root fits on all of them, so the
    # rounds (and the policy) are those of one process
    cfg = tmp_path / "expert.toml"
    cfg.write_text('[scenario]\nsource = "synthetic"\nn_debris = 6\n[ppo]\nnetwork = "set"\nset_hidden = 8\n'
                   "hidden = 16\neval_cases = 2\nnum_envs = 4\nn_steps = 64\nminibatch = 16\n"
                   "[mcts]\nrl_simulations = 6\n"
                   "[expert]\nrounds = 2\nepisodes = 6\nsimulations = 6\nminibatch = 16\nepochs = 2\n"
                   "policy_play = 0.5\n")
    args = ["train", "--config", str(cfg), "--threads", "1", "--quiet", "--seed", "4"]
    run([kessler] + args + ["--out", str(tmp_path / "one")])
    p = run(MPIRUN + ["2", kessler] + args + ["--out", str(tmp_path / "two")])
    assert "expert iteration: 2 rounds" in p.stdout and "same weights" in p.stdout, p.stdout
    times = ["time/search_s", "time/fit_s", "time/eval_s"]
    assert table(tmp_path / "one" / "expert.csv", times) == table(tmp_path / "two" / "expert.csv", times)
    # and PPO after the rounds runs data-parallel from the same network
    p = run(MPIRUN + ["2", kessler] + args + ["--out", str(tmp_path / "two"), "--resume", "--steps", "128"])
    assert "same weights" in p.stdout
