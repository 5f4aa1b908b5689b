"""Fault injection: SIGKILL of kessler eval while it writes its results (a reader sees the old
complete set or the new one, no temporary file is left), an existing result folder kept unless
--force, and SIGKILL of kessler train (--resume loses at most one checkpoint interval)."""
import csv
import json
import os
import random
import signal
import subprocess
import time

RESULTS = ("episodes.csv", "summary.csv", "summary.md", "missions.json")


def run(cmd, ok=True):
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    if ok:
        assert p.returncode == 0, p.stderr + p.stdout
    return p


def untimed(folder):
    """The result set without its wall times (decision_ms columns, the wall-time line)."""
    out = {}
    for name in RESULTS:
        text = (folder / name).read_text()
        if name.endswith(".csv"):
            rows = list(csv.reader(text.splitlines()))
            drop = {k for k, h in enumerate(rows[0]) if "decision_ms" in h}
            text = "\n".join(",".join(v for k, v in enumerate(r) if k not in drop) for r in rows)
        elif name == "summary.md":
            text = "\n".join(l for l in text.splitlines() if "wall time" not in l and "decision [ms]" not in l
                             and not l.startswith("|"))
        elif name == "missions.json":
            ms = json.loads(text)
            for m in ms:
                m.pop("decision_ms", None)
                m.get("result", {}).pop("decision_ms", None)
            text = json.dumps(ms, sort_keys=True)
        out[name] = text
    return out


def eval_cmd(kessler_bin, out, trials, force=True):
    return [kessler_bin, "eval", "--strategies", "greedy-greedy,beam", "--cases", "6", "--trials", str(trials),
            "--jobs", "1", "--quiet", "--out", str(out)] + (["--force"] if force else [])


def test_existing_results_are_kept_unless_forced(kessler_bin, tmp_path):
    out = tmp_path / "r"
    run(eval_cmd(kessler_bin, out, 1, force=False))
    (out / "notes.txt").write_text("mine")
    before = (out / "episodes.csv").read_text()
    p = run(eval_cmd(kessler_bin, out, 2, force=False), ok=False)
    assert p.returncode != 0 and "--force" in p.stderr and "episodes.csv" in p.stderr
    assert (out / "episodes.csv").read_text() == before
    run(eval_cmd(kessler_bin, out, 2))
    assert (out / "episodes.csv").read_text() != before
    assert (out / "notes.txt").read_text() == "mine"  # not a result: carried over


def test_sigkill_during_the_writes_leaves_the_old_or_the_new_set(kessler_bin, tmp_path):
    old, new, out = tmp_path / "old", tmp_path / "new", tmp_path / "out"
    run(eval_cmd(kessler_bin, old, 1))
    t0 = time.monotonic()
    run(eval_cmd(kessler_bin, new, 2))
    duration = time.monotonic() - t0
    want_old, want_new = untimed(old), untimed(new)
    assert want_old != want_new
    rng = random.Random(7)
    seen = {"old": 0, "new": 0}
    for k in range(20):
        # the folder starts as the old set; a run writing the new set is killed at a time drawn
        # across its last part (the write phase is at the end)
        run(["cp", "-r", str(old), str(out)]) if not out.exists() else None
        p = subprocess.Popen(eval_cmd(kessler_bin, out, 2), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(duration * rng.uniform(0.6, 1.15))
        p.send_signal(signal.SIGKILL)
        p.wait()
        names = os.listdir(out)
        assert not [n for n in names if n.endswith(".tmp")], names
        got = untimed(out)
        kind = "old" if got == want_old else "new" if got == want_new else None
        assert kind, f"kill {k}: a mixed result folder"
        seen[kind] += 1
        if kind == "new":
            subprocess.run(["rm", "-rf", str(out)], check=True)
    assert seen["old"] > 0 or seen["new"] > 0
    # a staging folder left by a kill is removed by the next run that commits
    run(eval_cmd(kessler_bin, out, 2))
    assert not [n for n in os.listdir(tmp_path) if ".staging-" in n]
    assert untimed(out) == want_new


def test_sigkill_of_training_loses_at_most_one_checkpoint_interval(kessler_bin, tmp_path):
    cfg = tmp_path / "t.toml"
    cfg.write_text('[scenario]\nsource = "synthetic"\nn_debris = 5\n[hazard]\nprobability = 0.0\n'
                   "[ppo]\nhidden = 16\nnum_envs = 4\nn_steps = 64\nminibatch = 32\nepochs = 1\n"
                   "eval_every = 0\ncheckpoint_every = 2\n")
    out = tmp_path / "run"
    p = subprocess.Popen([kessler_bin, "train", "--config", str(cfg), "--steps", "100000000", "--threads", "1",
                          "--out", str(out), "--quiet"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        rows = list(csv.DictReader(open(out / "progress.csv"))) if (out / "progress.csv").exists() else []
        if len(rows) >= 6:
            break
        time.sleep(0.05)
    p.send_signal(signal.SIGKILL)
    p.wait()
    # a kill between a write's link and its rename leaves that one name; the next write of the
    # same file removes it (checked after the resume below)
    assert len([n for n in os.listdir(out) if n.endswith(".tmp")]) <= 1
    rows = list(csv.DictReader(open(out / "progress.csv")))
    last_seen = int(rows[-1]["update"])
    # the checkpoint left is the last one written: every 2 updates, and at least as far as the
    # progress rows seen (they are written with each checkpoint), so at most one interval is lost
    with open(out / "checkpoint.kckpt", "rb") as f:
        assert f.readline().strip() == b"KESSLER-CHECKPOINT 1"
        header = json.loads(f.read(int(f.readline())))
    ckpt = header["update"]
    assert ckpt % 2 == 0 and ckpt >= last_seen >= 6
    run([kessler_bin, "train", "--resume", "--steps", str(64 * (ckpt + 4)), "--threads", "1",
         "--out", str(out), "--quiet"])
    after = list(csv.DictReader(open(out / "progress.csv")))
    assert [int(r["update"]) for r in after] == list(range(1, ckpt + 5))  # no gap, no repeat
    assert not [n for n in os.listdir(out) if n.endswith(".tmp")]
    assert int(after[-1]["global_step"]) == 64 * (ckpt + 4)
