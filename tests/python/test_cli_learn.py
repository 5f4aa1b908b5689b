"""kessler train / eval with a policy / report, end to end through the command line."""
import csv
import subprocess

import pytest

TINY = """
[scenario]
source = "synthetic"
n_debris = 3

[hazard]
probability = 0.3

[ppo]
hidden = 16
num_envs = 4
n_steps = 64
minibatch = 32
epochs = 1
eval_every = 2
eval_cases = 2
checkpoint_every = 2
"""


def run(cmd, ok=True):
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    if ok:
        assert p.returncode == 0, p.stderr + p.stdout
    return p


def has_train(kessler_bin):
    return "train" in run([kessler_bin, "--help"]).stdout


def train_tiny(kessler_bin, tmp_path, steps, *extra):
    """Trains the TINY configuration into tmp_path/run; returns (config file, run folder)."""
    if not has_train(kessler_bin):
        pytest.skip("built without LibTorch")
    cfg = tmp_path / "tiny.toml"
    cfg.write_text(TINY)
    out = tmp_path / "run"
    run([kessler_bin, "train", "--config", str(cfg), "--steps", str(steps), "--out", str(out), "--quiet", *extra])
    return cfg, out


def test_train_resume_eval_report(kessler_bin, tmp_path):
    cfg, out = train_tiny(kessler_bin, tmp_path, 128, "--threads", "1")
    for name in ("config.toml", "checkpoint.kckpt", "policy.kpol", "progress.csv", "validation.csv"):
        assert (out / name).exists(), name
    # a second plain run into the same folder is refused; --resume continues the step count
    p = run([kessler_bin, "train", "--config", str(cfg), "--steps", "128", "--out", str(out), "--quiet"], ok=False)
    assert p.returncode != 0 and "--resume" in p.stderr
    run([kessler_bin, "train", "--resume", "--steps", "256", "--out", str(out), "--quiet", "--threads", "1"])
    rows = list(csv.DictReader(open(out / "progress.csv")))
    assert [int(r["global_step"]) for r in rows] == [64, 128, 192, 256]
    assert {"charts/episodic_return", "losses/approx_kl", "charts/SPS"} <= set(rows[0])

    # the policy drives all eight strategies
    ev = tmp_path / "eval"
    run([kessler_bin, "eval", "--config", str(cfg), "--policy", str(out / "policy.kpol"), "--cases", "2",
         "--trials", "1", "--mcts-sims", "5", "--rl-mcts-sims", "5", "--out", str(ev), "--quiet"])
    strategies = {r["strategy"] for r in csv.DictReader(open(ev / "episodes.csv"))}
    assert strategies == {"rl-rl", "rl-greedy", "greedy-rl", "rl-mcts", "greedy-greedy", "mcts", "beam", "random"}

    # the training curve
    run([kessler_bin, "report", str(out)])
    assert (out / "training_curve.png").stat().st_size > 1000


def test_policy_errors_name_the_file(kessler_bin, tmp_path):
    cfg, out = train_tiny(kessler_bin, tmp_path, 64)
    # another mission configuration
    p = run([kessler_bin, "eval", "--policy", str(out / "policy.kpol"), "--strategies", "rl-rl", "--cases", "1",
             "--trials", "1", "--out", str(tmp_path / "e"), "--quiet"], ok=False)
    assert p.returncode != 0 and "policy.kpol" in p.stderr and "does not fit" in p.stderr
    # a truncated file
    bad = tmp_path / "bad.kpol"
    bad.write_bytes((out / "policy.kpol").read_bytes()[:-10])
    p = run([kessler_bin, "eval", "--config", str(cfg), "--policy", str(bad), "--strategies", "rl-rl", "--cases", "1",
             "--trials", "1", "--out", str(tmp_path / "e"), "--quiet"], ok=False)
    assert p.returncode != 0 and "bad.kpol" in p.stderr and "truncated" in p.stderr
    # a corrupt checkpoint stops --resume with its name
    ck = out / "checkpoint.kckpt"
    data = bytearray(ck.read_bytes())
    data[-100] ^= 0xFF
    ck.write_bytes(bytes(data))
    p = run([kessler_bin, "train", "--resume", "--steps", "128", "--out", str(out), "--quiet"], ok=False)
    assert p.returncode != 0 and "checkpoint.kckpt" in p.stderr and "checksum" in p.stderr


def test_expert_iteration_train_eval_report(kessler_bin, tmp_path):
    """[expert] rounds through the command line: expert.csv, a policy that guides rl-mcts, the
    report's expert curve; a policy without the configuration's shape is refused for rl-mcts."""
    if not has_train(kessler_bin):
        pytest.skip("built without LibTorch")
    cfg = tmp_path / "expert.toml"
    cfg.write_text('[scenario]\nsource = "synthetic"\nn_debris = 6\n[ppo]\nnetwork = "set"\nset_hidden = 8\n'
                   "hidden = 16\neval_cases = 2\n[mcts]\nrl_simulations = 6\n"
                   "[expert]\nrounds = 2\nepisodes = 4\nsimulations = 6\nminibatch = 16\nepochs = 2\npolicy_play = 0.5\n")
    out = tmp_path / "run"
    p = run([kessler_bin, "train", "--config", str(cfg), "--out", str(out), "--threads", "1"])
    assert "expert iteration: 2 rounds" in p.stdout
    rows = list(csv.DictReader(open(out / "expert.csv")))
    assert [int(r["round"]) for r in rows] == [0, 1, 2]
    assert {"eval/rl_rl", "eval/rl_mcts", "eval/value_mae", "losses/policy_ce"} <= set(rows[0])
    assert len(list(csv.DictReader(open(out / "progress.csv")))) == 0  # no PPO without --steps
    ev = tmp_path / "eval"
    run([kessler_bin, "eval", "--config", str(cfg), "--policy", str(out / "policy.kpol"), "--strategies",
         "rl-mcts,rl-rl", "--cases", "2", "--trials", "1", "--out", str(ev), "--quiet"])
    assert {r["strategy"] for r in csv.DictReader(open(ev / "episodes.csv"))} == {"rl-mcts", "rl-rl"}
    assert "rl-mcts: 6 simulations" in (ev / "summary.md").read_text()
    run([kessler_bin, "report", str(out)])
    assert (out / "expert_curve.png").stat().st_size > 1000
    # the policy of another mission configuration is refused for rl-mcts, naming the difference
    p = run([kessler_bin, "eval", "--policy", str(out / "policy.kpol"), "--strategies", "rl-mcts", "--cases", "1",
             "--trials", "1", "--out", str(tmp_path / "x"), "--quiet"], ok=False)
    assert p.returncode != 0 and "policy.kpol" in p.stderr, p.stderr


def test_attention_network_from_a_set_policy(kessler_bin, tmp_path):
    """network = "attn" through the command line: a run starts from a "set" policy (init_policy),
    its policy drives rl-rl; an "attn" policy cannot start a "set" run (the network is named)."""
    if not has_train(kessler_bin):
        pytest.skip("built without LibTorch")
    base = TINY.replace("[ppo]\n", '[ppo]\nnetwork = "set"\nset_hidden = 8\n')
    set_cfg = tmp_path / "set.toml"
    set_cfg.write_text(base)
    run([kessler_bin, "train", "--config", str(set_cfg), "--steps", "64", "--out", str(tmp_path / "set"),
         "--quiet", "--threads", "1"])
    attn_cfg = tmp_path / "attn.toml"
    attn_cfg.write_text(base.replace('network = "set"', 'network = "attn"') +
                        f'init_policy = "{tmp_path / "set" / "policy.kpol"}"\n')
    p = run([kessler_bin, "train", "--config", str(attn_cfg), "--steps", "128", "--out", str(tmp_path / "attn"),
             "--threads", "1"])
    assert "initial weights from" in p.stderr and "set/policy.kpol" in p.stderr
    ev = tmp_path / "eval"
    run([kessler_bin, "eval", "--config", str(attn_cfg), "--policy", str(tmp_path / "attn" / "policy.kpol"),
         "--strategies", "rl-rl,rl-greedy", "--cases", "2", "--trials", "1", "--out", str(ev), "--quiet"])
    assert {r["strategy"] for r in csv.DictReader(open(ev / "episodes.csv"))} == {"rl-rl", "rl-greedy"}
    back = tmp_path / "back.toml"
    back.write_text(base + f'init_policy = "{tmp_path / "attn" / "policy.kpol"}"\n')
    p = run([kessler_bin, "train", "--config", str(back), "--steps", "64", "--out", str(tmp_path / "back"),
             "--quiet"], ok=False)
    assert p.returncode != 0 and "its network is attn, this run's set" in p.stderr, p.stderr
