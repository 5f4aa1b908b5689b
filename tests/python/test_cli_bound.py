"""kessler bound through the command line: rows, the gap table of kessler eval --bounds, and bad input
(docs/bounds.md)."""
import csv
import pathlib
import subprocess


def run(cmd, ok=True):
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    if ok:
        assert p.returncode == 0, p.stderr + p.stdout
    return p



def small_config(tmp_path):
    cfg = tmp_path / "small.toml"
    cfg.write_text("[scenario]\nn_debris = 7\n")
    return str(cfg)


def test_bound_rows_eval_gaps_and_report(kessler_bin, tmp_path):
    cfg = small_config(tmp_path)
    out = tmp_path / "b"
    run([kessler_bin, "bound", "--config", cfg, "--cases", "3", "--first-case", "120", "--time-limit", "5",
         "--jobs", "2", "--quiet", "--out", str(out)])
    rows = list(csv.DictReader(open(out / "bounds.csv")))
    assert [int(r["case"]) for r in rows] == [120, 121, 122]
    for r in rows:
        assert int(r["upper_bound"]) >= int(r["hazard_free_bound"]) >= int(r["best_known"]) >= 1
        assert r["proven"] == "1"  # seven debris: the search ends well within 5 s
        assert r["mission"].startswith("DEBRIS_")
    ev = tmp_path / "e"
    run([kessler_bin, "eval", "--config", cfg, "--strategies", "greedy-greedy,random", "--cases", "3",
         "--first-case", "120", "--trials", "3", "--quiet", "--bounds", str(out), "--out", str(ev)])
    md = (ev / "summary.md").read_text()
    assert "gap to best known" in md
    gaps = list(csv.DictReader(open(ev / "gaps.csv")))
    for g in gaps:
        if g["case"] != "all":
            assert int(g["max_debris"]) <= int(g["upper_bound"])
    run([kessler_bin, "report", str(ev)])
    assert (ev / "bounds.png").exists()
    # a rerun into the same folder keeps the finished cases
    p = run([kessler_bin, "bound", "--config", cfg, "--cases", "3", "--first-case", "120", "--time-limit", "5",
             "--quiet", "--out", str(out)])
    assert "keeping 3 finished cases" in p.stderr


def test_bound_trials_rows_eval_and_resume(kessler_bin, tmp_path):
    cfg = small_config(tmp_path)
    out = tmp_path / "b"
    # the case bounds first: their missions start the per-trial searches, their bounds cap them
    run([kessler_bin, "bound", "--config", cfg, "--cases", "2", "--first-case", "120", "--time-limit", "5",
         "--quiet", "--out", str(out)])
    p = run([kessler_bin, "bound", "--config", cfg, "--cases", "2", "--first-case", "120", "--trials", "3",
             "--time-limit", "6", "--jobs", "2", "--quiet", "--out", str(out)])
    assert "starting from the 2 missions" in p.stderr
    cases = {int(r["case"]): r for r in csv.DictReader(open(out / "bounds.csv"))}
    rows = list(csv.DictReader(open(out / "trials.csv")))
    assert [(int(r["case"]), int(r["trial"])) for r in rows] == [(c, t) for c in (120, 121) for t in range(3)]
    for r in rows:
        assert int(cases[int(r["case"])]["upper_bound"]) >= int(r["upper_bound"]) >= int(r["best_known"]) >= 1
        assert r["proven"] == str(int(r["upper_bound"] == r["best_known"]))
        assert r["actions"] and r["mission"].startswith(("DEBRIS_", "CA_"))
    assert "bounds per trial" in (out / "trials.md").read_text()
    ev = tmp_path / "e"
    run([kessler_bin, "eval", "--config", cfg, "--strategies", "greedy-greedy,mcts", "--cases", "2",
         "--first-case", "120", "--trials", "4", "--mcts-sims", "30", "--quiet", "--bounds", str(out),
         "--out", str(ev)])
    assert "Per trial: gap" in (ev / "summary.md").read_text()
    tg = {r["strategy"]: r for r in csv.DictReader(open(ev / "trial-gaps.csv"))}
    assert set(tg) == {"greedy-greedy", "mcts"}
    for r in tg.values():
        assert int(r["episodes"]) == 6  # trial 3 has no row
        assert float(r["gap_bound"]) >= 0.0
    # a rerun keeps the finished trials
    p = run([kessler_bin, "bound", "--config", cfg, "--cases", "2", "--first-case", "120", "--trials", "3",
             "--time-limit", "6", "--quiet", "--out", str(out)])
    assert "keeping 6 finished trials" in p.stderr
    p = run([kessler_bin, "bound", "--config", cfg, "--cases", "1", "--trials", "0", "--quiet", "--out",
             str(tmp_path / "z")], ok=False)
    assert p.returncode != 0 and "--trials" in p.stderr + p.stdout


def test_bound_bad_input_is_refused(kessler_bin, tmp_path):
    cfg = small_config(tmp_path)
    other = tmp_path / "other"
    other.mkdir()
    (other / "episodes.csv").write_text("x\n")
    for args, needle in [(["--time-limit", "0"], "--time-limit"),
                         (["--time-limit", "-3"], "--time-limit"),
                         (["--first-case", "-1"], "--first-case"),
                         (["--cases", "0"], "--cases"),
                         (["--out", str(other)], "holds other results")]:
        base = {"--cases": "1", "--time-limit": "1", "--out": str(tmp_path / "x")}
        base.update(dict(zip(args[::2], args[1::2])))
        cmd = [kessler_bin, "bound", "--config", cfg, "--quiet"] + [x for kv in base.items() for x in kv]
        p = run(cmd, ok=False)
        assert p.returncode != 0, args
        assert needle in p.stderr + p.stdout, (args, p.stderr)
    assert (other / "episodes.csv").read_text() == "x\n"
    # bounds of another configuration are refused by eval --bounds
    b = tmp_path / "b"
    run([kessler_bin, "bound", "--config", cfg, "--cases", "1", "--time-limit", "1", "--quiet", "--out", str(b)])
    p = run([kessler_bin, "eval", "--strategies", "greedy-greedy", "--cases", "1", "--trials", "1", "--quiet",
             "--bounds", str(b), "--out", str(tmp_path / "e")], ok=False)
    assert p.returncode != 0 and "another configuration" in p.stderr, p.stderr


def test_bound_best_from(kessler_bin, tmp_path):
    """--best-from: further strategies start the best known; recorded in best_from.txt, a folder of
    other planners' rows is refused, as are unknown names, --trials and a policy of another
    configuration."""
    cfg = small_config(tmp_path)
    out = tmp_path / "b"
    base = [kessler_bin, "bound", "--config", cfg, "--cases", "2", "--first-case", "120", "--time-limit", "3",
            "--quiet"]
    run(base + ["--best-from", "greedy-greedy,mcts", "--out", str(out)])
    assert (out / "best_from.txt").read_text() == "strategies: greedy-greedy,mcts\n"
    assert "best known missions also from (best_from.txt): strategies: greedy-greedy,mcts" in (
        out / "bounds.md").read_text()
    for r in csv.DictReader(open(out / "bounds.csv")):
        assert r["best_source"] in ("greedy", "beam", "search", "greedy-greedy", "mcts"), r
        assert int(r["hazard_free_bound"]) >= int(r["best_known"]) >= 1
    p = run(base + ["--best-from", "greedy-greedy,mcts", "--out", str(out)])
    assert "keeping 2 finished cases" in p.stderr
    for extra, needle in [([], "came from other planners"),
                          (["--best-from", "mcts"], "came from other planners"),
                          (["--best-from", "mcts,foo"], "unknown strategy 'foo'"),
                          (["--best-from", "mcts,mcts"], "named more than once"),
                          (["--best-from", "mcts", "--trials", "2"], "not to --trials"),
                          (["--best-from", "rl-rl"], "does not fit this configuration")]:
        p = run(base + extra + ["--out", str(out)], ok=False)
        assert p.returncode != 0 and needle in p.stderr, (extra, p.stderr)
    assert (out / "best_from.txt").read_text() == "strategies: greedy-greedy,mcts\n"


def fnv1a64(data):
    """FNV-1a 64 (Fowler, Noll, Vo: offset basis 0xcbf29ce484222325, prime 0x100000001b3)."""
    h = 0xcbf29ce484222325
    for b in data:
        h = ((h ^ b) * 0x100000001b3) & 0xFFFFFFFFFFFFFFFF
    return h


def test_bound_best_from_names_the_policy(kessler_bin, tmp_path):
    """With an RL strategy, best_from.txt and bounds.md name the bundled policy and the checksum of
    its bytes."""
    out = tmp_path / "b"
    run([kessler_bin, "bound", "--preset", "tanker", "--cases", "1", "--time-limit", "2", "--quiet",
         "--best-from", "rl-rl", "--out", str(out)])
    kpol = pathlib.Path(__file__).resolve().parents[2] / "models" / "tanker-gamma1.kpol"
    policy = f"policy: models/tanker-gamma1.kpol (bundled) (fnv1a64 {fnv1a64(kpol.read_bytes()):016x})"
    assert (out / "best_from.txt").read_text() == f"strategies: rl-rl\n{policy}\n"
    assert f"best known missions also from (best_from.txt): strategies: rl-rl; {policy}\n" in (
        out / "bounds.md").read_text()
