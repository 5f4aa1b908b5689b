"""kessler eval / plan / report through the command line: planner options, --first-case, and a report
folder whose name a shell would misread."""
import csv
import json
import pathlib
import subprocess


def run(cmd, ok=True):
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    if ok:
        assert p.returncode == 0, p.stderr + p.stdout
    return p


def test_first_case_and_planner_options(kessler_bin, tmp_path):
    out = tmp_path / "e"
    run([kessler_bin, "eval", "--strategies", "greedy-greedy,beam,mcts", "--cases", "2", "--trials", "1",
         "--first-case", "150", "--mcts-sims", "20", "--beam-width", "4", "--beam-depth", "2", "--quiet", "--out", str(out)])
    rows = list(csv.DictReader(open(out / "episodes.csv")))
    assert sorted({int(r["case"]) for r in rows}) == [150, 151]
    assert {r["scenario_seed"] for r in rows} == {"1000150", "1000151"}
    md = (out / "summary.md").read_text()
    assert "MCTS: 20 simulations" in md and "beam: width 4, depth 2" in md
    # the example missions are the first evaluated case's trial 0, as its episodes row says
    examples = json.loads((out / "missions.json").read_text())
    assert [m["strategy"] for m in examples] == ["greedy-greedy", "beam", "mcts"]
    for m in examples:
        row = next(r for r in rows if r["strategy"] == m["strategy"] and r["case"] == "150" and r["trial"] == "0")
        assert (m["case"], m["trial"], m["scenario_seed"]) == (150, 0, 1000150)
        assert m["hazard_seed"] == int(row["hazard_seed"]) and m["reason"] == row["reason"]


def test_bad_planner_options_are_refused_and_write_nothing(kessler_bin, tmp_path):
    for args, needle in [(["--mcts-sims", "0"], "[mcts] simulations"),
                         (["--mcts-evaluator", "oracle"], "rollout, heuristic"),
                         (["--beam-width", "-3"], "[beam] width"),
                         (["--rl-rollout-seeds", "0"], "[rollout] hazard_seeds"),
                         (["--rl-rollout-margin", "-1"], "[rollout] margin"),
                         (["--rl-rollout-detours", "maybe"], "--rl-rollout-detours"),
                         (["--rl-lookahead-depth", "0"], "[lookahead] depth"),
                         (["--rl-lookahead-margin", "-1"], "[lookahead] margin"),
                         (["--mcts-c", "nan"], "mcts"),
                         (["--mcts-sims", "5\n[ppo]\nhidden = 1"], "--mcts-sims")]:
        out = tmp_path / "x"
        p = run([kessler_bin, "eval", "--strategies", "mcts", "--cases", "1", "--trials", "1", "--out", str(out)] + args,
                ok=False)
        assert p.returncode != 0, args
        assert needle in p.stderr + p.stdout, (args, p.stderr)
        assert not out.exists()


def test_report_takes_a_folder_name_with_quotes(kessler_bin, tmp_path):
    out = tmp_path / "it's \"here\"; touch INJECTED"
    run([kessler_bin, "plan", "--strategy", "greedy-greedy", "--case", "1", "--out", str(out)])
    # the plan's missions.json is a result: the evaluation replaces it only when asked
    run([kessler_bin, "eval", "--strategies", "greedy-greedy", "--cases", "2", "--trials", "1", "--quiet", "--force",
         "--out", str(out)])
    run([kessler_bin, "report", str(out)])
    assert (out / "debris_per_case.png").exists()
    assert not (tmp_path / "INJECTED").exists()
    p = run([kessler_bin, "report", str(tmp_path / "missing")], ok=False)
    assert p.returncode != 0 and "not a folder" in p.stderr


def test_tanker_preset_takes_its_bundled_policy(kessler_bin, tmp_path):
    """Without --policy, the RL strategies on --preset tanker use models/tanker-gamma1.kpol (the summary names it);
    rl-beam runs when named, with its own width and depth."""
    out = tmp_path / "p"
    p = run([kessler_bin, "eval", "--preset", "tanker", "--strategies", "rl-rl,rl-mcts,rl-beam", "--rl-mcts-sims", "10",
             "--rl-beam-width", "20", "--cases", "1", "--trials", "1", "--quiet", "--out", str(out)])
    rows = list(csv.DictReader(open(out / "episodes.csv")))
    assert {r["strategy"] for r in rows} == {"rl-rl", "rl-mcts", "rl-beam"}
    assert all(int(r["debris_visited"]) >= 10 for r in rows), rows
    summary = (out / "summary.md").read_text()
    assert "- policy: models/tanker-gamma1.kpol (bundled)" in summary
    assert "- rl-beam: width 20, depth 1, ranked by the policy's completion" in summary


def test_rl_rollout_runs_when_named_with_its_own_settings(kessler_bin, tmp_path):
    """rl-rollout (the policy improved by one step of hazard completions) is not in the default list; named,
    it runs with the [rollout] settings given on the command line and the summary states them."""
    out = tmp_path / "r"
    run([kessler_bin, "eval", "--preset", "tanker", "--strategies", "rl-rl,rl-rollout", "--rl-rollout-seeds", "2",
         "--rl-rollout-top", "3", "--rl-rollout-margin", "0.5", "--rl-rollout-detours", "false", "--cases", "1",
         "--trials", "1", "--quiet", "--out", str(out)])
    rows = list(csv.DictReader(open(out / "episodes.csv")))
    assert {r["strategy"] for r in rows} == {"rl-rl", "rl-rollout"}
    assert all(int(r["debris_visited"]) >= 10 for r in rows), rows
    summary = (out / "summary.md").read_text()
    assert ("- rl-rollout: the top 3 actions valued by 2 completions with hazards each, margin 0.5 visits, detours "
            "not valued") in summary


def test_each_preset_takes_the_bundled_policy_that_fits(kessler_bin, tmp_path):
    """paper -> models/paper-dagger.kpol, coplanar-depot -> models/coplanar-depot.kpol; a configuration
    that no bundled policy fits is refused naming paper-dagger.kpol's first difference."""
    for preset, name in (("paper", "paper-dagger.kpol"), ("coplanar-depot", "coplanar-depot.kpol")):
        out = tmp_path / preset
        run([kessler_bin, "eval", "--preset", preset, "--strategies", "rl-rl", "--cases", "1", "--trials", "1",
             "--quiet", "--out", str(out)])
        assert f"- policy: models/{name} (bundled)" in (out / "summary.md").read_text()
    cfg = tmp_path / "other.toml"
    cfg.write_text("[budget]\ndv_max_kms = 2.5\n")
    p = run([kessler_bin, "eval", "--config", str(cfg), "--strategies", "rl-rl", "--cases", "1", "--trials", "1",
             "--quiet", "--out", str(tmp_path / "o")], ok=False)
    assert p.returncode != 0 and "paper-dagger.kpol" in p.stderr and "dv_max_kms" in p.stderr, p.stderr


def assert_replays_record(out, record, episodes, cols):
    """The episodes.csv in out holds `episodes` rows, and each equals in cols the row of the same
    strategy, case and trial in docs/results/<record>."""
    root = pathlib.Path(__file__).resolve().parents[2]
    key = lambda r: (r["strategy"], r["case"], r["trial"])
    got = {key(r): tuple(r[c] for c in cols) for r in csv.DictReader(open(out / "episodes.csv"))}
    want = {key(r): tuple(r[c] for c in cols) for r in csv.DictReader(open(root / "docs" / "results" / record))
            if key(r) in got}
    assert len(got) == episodes and got == want, (got, want)


def test_bundled_tanker_policy_replays_its_record(kessler_bin, tmp_path):
    """The tanker default, models/tanker-gamma1.kpol, taken without --policy, fits the tanker preset, and
    its rl-rl, rl-greedy and greedy-rl episodes of cases 0-1, trial 0 repeat those of its record
    (docs/results/attention/tanker-gamma1-chain-stage3-swa14-6M-rl-greedy-test.csv, 10 trials per case,
    evaluated with --policy before it became the default)."""
    out = tmp_path / "g1"
    run([kessler_bin, "eval", "--preset", "tanker",
         "--strategies", "rl-rl,rl-greedy,greedy-rl", "--cases", "2", "--trials", "1", "--quiet", "--out", str(out)])
    assert "- policy: models/tanker-gamma1.kpol (bundled)" in (out / "summary.md").read_text()
    assert_replays_record(out, "attention/tanker-gamma1-chain-stage3-swa14-6M-rl-greedy-test.csv", 6,
                          ("hazard_seed", "debris_visited", "refuels"))


def test_tanker_rl_mcts_defaults_replay_their_record(kessler_bin, tmp_path):
    """rl-mcts on --preset tanker with no planner option (models/tanker-gamma1.kpol, the preset's 40
    simulations) repeats case 0, trial 0 of its record (docs/results/rl-mcts-best/tanker-gamma1-test.csv,
    made with --policy and --rl-mcts-sims 40)."""
    out = tmp_path / "m"
    run([kessler_bin, "eval", "--preset", "tanker", "--strategies", "rl-mcts", "--cases", "1", "--trials", "1",
         "--quiet", "--out", str(out)])
    summary = (out / "summary.md").read_text()
    assert "- rl-mcts: 40 simulations" in summary and "- policy: models/tanker-gamma1.kpol (bundled)" in summary
    assert_replays_record(out, "rl-mcts-best/tanker-gamma1-test.csv", 1,
                          ("hazard_seed", "debris_visited", "refuels", "decisions", "reason"))


def test_rl_lookahead_runs_when_named_and_its_defaults_replay_their_record(kessler_bin, tmp_path):
    """rl-lookahead (the reactive budget's planner) is not in the default list; named on --preset tanker with
    no planner option it runs at its defaults (top 1, depth 5, margin 0.25) with the bundled
    models/tanker-gamma1.kpol, the summary states them, and cases 0-1, trial 0 repeat its record
    (docs/results/rl-lookahead/tanker-test.csv). Its settings come from the command line too."""
    out = tmp_path / "la"
    run([kessler_bin, "eval", "--preset", "tanker", "--strategies", "rl-lookahead", "--cases", "2", "--trials", "1",
         "--quiet", "--out", str(out)])
    summary = (out / "summary.md").read_text()
    assert ("- rl-lookahead: the policy's choice and its 1 most likely other affordable action, each flown 5 steps "
            "with no new hazard, then the value network; margin 0.25 visits") in summary, summary
    assert "- policy: models/tanker-gamma1.kpol (bundled)" in summary
    assert_replays_record(out, "rl-lookahead/tanker-test.csv", 2,
                          ("hazard_seed", "debris_visited", "refuels", "decisions", "reason"))
    out2 = tmp_path / "la2"
    run([kessler_bin, "eval", "--preset", "tanker", "--strategies", "rl-lookahead", "--rl-lookahead-top", "2",
         "--rl-lookahead-depth", "3", "--rl-lookahead-margin", "0.5", "--cases", "1", "--trials", "1", "--quiet",
         "--out", str(out2)])
    assert ("its 2 most likely other affordable actions, each flown 3 steps with no new hazard, then the value "
            "network; margin 0.5 visits") in (out2 / "summary.md").read_text()
    out3 = tmp_path / "la10"  # depth 10, where most of the own choice's completions are reused
    run([kessler_bin, "eval", "--preset", "tanker", "--strategies", "rl-lookahead", "--rl-lookahead-depth", "10",
         "--cases", "2", "--trials", "1", "--quiet", "--out", str(out3)])
    assert_replays_record(out3, "rl-lookahead/tanker-depth10-test.csv", 2,
                          ("hazard_seed", "debris_visited", "refuels", "decisions", "reason"))


def test_the_bundled_lookahead_clone_replays_its_record(kessler_bin, tmp_path):
    """models/tanker-lookahead-clone.kpol (rl-lookahead at depth 10 cloned into tanker-gamma1.kpol's
    weights, docs/results/lookahead-clone/) flies the rl-rl missions of its record."""
    out = tmp_path / "clone"
    root = pathlib.Path(__file__).resolve().parents[2]
    run([kessler_bin, "eval", "--preset", "tanker", "--strategies", "rl-rl", "--policy",
         str(root / "models" / "tanker-lookahead-clone.kpol"), "--cases", "3", "--trials", "1", "--quiet",
         "--out", str(out)])
    assert_replays_record(out, "lookahead-clone/long-rl-rl-test.csv", 3,
                          ("hazard_seed", "debris_visited", "refuels", "decisions", "reason"))


def test_tanker_preset_runs_the_protocol(kessler_bin, tmp_path):
    out = tmp_path / "t"
    run([kessler_bin, "eval", "--preset", "tanker", "--strategies", "greedy-greedy,random", "--cases", "2", "--trials", "1",
         "--quiet", "--out", str(out)])
    rows = list(csv.DictReader(open(out / "episodes.csv")))
    greedy = [int(r["debris_visited"]) for r in rows if r["strategy"] == "greedy-greedy"]
    assert min(greedy) >= 10  # the paper's regime: a refuel costs no transfer


def test_strategy_lists_and_unwritable_outputs_are_refused_before_any_work(kessler_bin, tmp_path):
    for strategies, needle in [(",", "no strategy given"), ("greedy-greedy,greedy-greedy", "named more than once"),
                               ("greedy-greedy,oracle", "unknown strategy 'oracle'")]:
        out = tmp_path / "s"
        p = run([kessler_bin, "eval", "--strategies", strategies, "--cases", "1", "--trials", "1", "--out", str(out)],
                ok=False)
        assert p.returncode != 0 and needle in p.stderr, (strategies, p.stderr)
        assert not out.exists()
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    p = run([kessler_bin, "eval", "--strategies", "greedy-greedy", "--cases", "1", "--trials", "1", "--quiet",
             "--out", str(blocker / "sub")], ok=False)
    assert p.returncode != 0 and "--out" in p.stderr and "episodes" not in p.stdout, p.stderr


def test_negative_seeds_are_refused(kessler_bin, tmp_path):
    for cmd in (["scenario", "--seed", "-1"], ["train", "--seed", "-3", "--steps", "10", "--out", str(tmp_path / "t")]):
        p = run([kessler_bin] + cmd, ok=False)
        if "train" in cmd and "train" not in run([kessler_bin, "--help"]).stdout:
            continue  # built without LibTorch
        assert p.returncode != 0, cmd
        assert "non-negative integer" in p.stderr, p.stderr
    assert not (tmp_path / "t").exists()
