"""Python front end of the environment and the Gymnasium-style wrapper's contract."""
import numpy as np
import pytest

import kessler
from kessler.gym import KesslerEnv


def test_env_api():
    env = kessler.Env(preset="paper", seed=3)
    obs, info = env.reset(seed=3)
    assert obs.dtype == np.float32 and obs.shape == (env.obs_size,)
    assert env.n_debris == 50 and env.n_actions == 151
    m = env.action_masks()
    assert m.dtype == np.bool_ and m.shape == (151,) and m[:50].all() and not m[50:].any()
    t = env.transfer(0)
    assert t.dv > 0 and t.duration > 0
    st = env.state()
    assert st["time"] == 0.0 and st["fuel"] == 1.0 and st["eligible"] is False
    table = env.debris_table()
    assert len(table) == 50 and {"index", "norad_id", "a", "e", "i", "raan", "u", "visited"} <= set(table[0])
    rng = np.random.default_rng(0)
    while True:
        a = int(rng.choice(np.flatnonzero(env.action_masks())))
        obs, r, term, trunc, info = env.step(a)
        assert set(info) >= {"reason", "dv", "duration", "hazard"}
        assert np.isfinite(obs).all()
        if term or trunc:
            assert info["reason"] in {"fuel_exhausted", "time_exhausted", "collision", "invalid_action",
                                      "no_feasible_action", "all_visited", "step_limit"}
            break
        assert info["reason"] == ""
    tr = env.trace()
    assert tr and {"label", "dv", "duration", "fuel_after", "time_after", "hazard"} <= set(tr[0])


def test_determinism_and_clone():
    def run(env, seed):
        env.reset(seed=seed)
        rng = np.random.default_rng(1)
        out = []
        while True:
            a = int(rng.choice(np.flatnonzero(env.action_masks())))
            _, r, term, trunc, info = env.step(a)
            out.append((a, r, info["dv"], info["hazard"]))
            if term or trunc:
                return out, env.mission_string()

    cfg = {"env": {"mask_infeasible": True}}
    assert run(kessler.Env(config=cfg), 5) == run(kessler.Env(config=cfg), 5)
    env = kessler.Env(config=cfg)
    env.reset(seed=9)
    env.step(int(np.flatnonzero(env.action_masks())[0]))
    c = env.clone()
    before = env.state()
    c.step(int(np.flatnonzero(c.action_masks())[0]))
    assert env.state() == before


def test_config_errors_and_round_trip(tmp_path):
    text = kessler.config_toml(preset="coplanar-depot")
    p = tmp_path / "c.toml"
    p.write_text(text)
    assert kessler.config_toml(config=str(p)) == text
    bad = tmp_path / "bad.toml"
    bad.write_text("[hazard]\nprobabilty = 0.5\n")
    with pytest.raises(ValueError, match=r"bad.toml:2.*\[hazard\] probabilty.*unknown key"):
        kessler.Env(config=str(bad))
    with pytest.raises(ValueError, match="out of range"):
        kessler.Env(config={"budget": {"dv_max_kms": -1.0}})


def test_vector_env():
    v = kessler.VectorEnv(4, seed=10, threads=2)
    obs = v.reset()
    assert obs.shape == (4, v.obs_size)
    m = v.action_masks()
    assert m.shape == (4, v.n_actions)
    acts = np.array([int(np.flatnonzero(row)[0]) for row in m])
    obs, rew, term, trunc = v.step(acts)
    assert obs.shape == (4, v.obs_size) and rew.shape == (4,) and term.dtype == np.bool_


def test_gym_wrapper_contract():
    env = KesslerEnv(preset="paper", seed=0)
    assert env.observation_space.shape == (env.unwrapped_env.obs_size,)
    assert env.observation_space.dtype == np.float32
    assert env.action_space.n == 151
    obs, info = env.reset(seed=1)
    assert env.observation_space.contains(obs)
    mask = env.action_masks()
    assert mask.dtype == np.bool_ and mask.shape == (151,)
    out = env.step(int(np.flatnonzero(mask)[0]))
    assert len(out) == 5
    obs, r, term, trunc, info = out
    assert isinstance(r, float) and isinstance(term, bool) and isinstance(trunc, bool)
    assert env.observation_space.contains(obs)


def test_random_policy_script():
    # scripts/random_policy.py: every episode ends with a reason, the counts add up, and the same
    # seeds give the same summary.
    import importlib.util
    import pathlib
    path = pathlib.Path(__file__).resolve().parents[2] / "scripts" / "random_policy.py"
    spec = importlib.util.spec_from_file_location("random_policy", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    r = mod.run("paper", 8)
    assert r["episodes"] == 8 and sum(r["reasons"].values()) == 8
    assert "" not in r["reasons"]
    assert 0 <= r["mean_debris"] <= r["max_debris"] <= 50
    assert r["mean_steps"] >= 1
    assert mod.run("paper", 8) == r


def test_plan_sampling_refuses_steps_that_never_end():
    # a step of zero, below zero, not a number, or so small that it gives millions of points used to
    # loop forever holding the GIL
    import kessler
    plan = kessler.Env(seed=0).transfer(0)
    for bad in (0.0, -1.0, float("nan"), float("inf"), 1e-9):
        with pytest.raises(ValueError, match="TransferPlan.sample"):
            plan.sample(bad)
    t, xyz = plan.sample(60.0)
    assert len(t) == xyz.shape[0] > 10


def test_vector_env_refuses_bad_actions_on_threads():
    # used to abort the process (an exception on a pool worker) or crash on -1 actions
    v = kessler.VectorEnv(4, seed=0, threads=2)
    v.reset()
    good = np.array([int(m.nonzero()[0][0]) for m in v.action_masks()], dtype=np.int64)
    for bad, err in [(np.full(4, -1), ValueError), (np.full(4, 10 ** 6), ValueError), (good.astype(float) + 0.5, TypeError),
                     (np.stack([good, good]), ValueError), (good[:3], ValueError),
                     (np.array([2 ** 40] * 4, dtype=np.int64), ValueError)]:
        with pytest.raises(err, match="VectorEnv.step"):
            v.step(bad)
    obs, rew, term, trunc = v.step(good)  # still usable afterwards
    assert obs.shape[0] == 4


def test_negative_or_huge_seeds_are_refused_not_wrapped():
    import pytest
    e = kessler.Env()
    for bad in (-1, 2**64):
        with pytest.raises(ValueError, match="seed"):
            e.reset(seed=bad)
        with pytest.raises(ValueError, match="hazard_seed"):
            e.reset(seed=1, options={"hazard_seed": bad})
    with pytest.raises(TypeError):
        e.reset(seed=1.5)
    assert e.reset(seed=2**64 - 1)[1]["scenario_seed"] == 2**64 - 1
