# usage: PYTHONPATH=build/python /usr/bin/python3 docs/results/paper-imitation/lookahead_gap.py
# How tight is the lookahead's way-home lower bound L(j, depot) against the exact depot transfer
# flown from j right after the rendezvous? paper preset, greedy-greedy trajectories.
import kessler as k, numpy as np
e = k.Env(config='[env]\nobserve_lookahead = true\n')
n = e.n_debris; F = 26; base = 9 + 4
ratios = []; gaps = []; wrong = 0; home_ok = 0
for seed in range(3000000, 3000100):
    obs, _ = e.reset(seed)
    while True:
        o = np.asarray(e.observation()); m = np.asarray(e.action_masks())
        fuel = e.state()['fuel_kms']
        vis = [j for j in range(n) if m[j]]
        if not vis: break
        for j in vis:
            dv_j = o[base + F*j + 9] * 6.0
            if dv_j >= fuel: continue
            lb = o[base + F*j + 13] * 6.0
            c = e.clone(); r = c.step(j)
            if c.state()['visited'] != e.state()['visited'] + 1: continue  # hazard drawn: nothing flown
            exact = np.asarray(c.observation())[10] * 6.0
            if fuel - dv_j - lb >= 0:
                home_ok += 1
                wrong += fuel - dv_j - exact < 0
            gaps.append(exact - lb); ratios.append(exact / max(lb, 1e-6))
        # greedy step: least dv valid visit, refuel if it + bound home exceeds fuel
        j = min(vis, key=lambda j: o[base + F*j + 9])
        a = j
        if m[n] and o[base + F*j + 9]*6.0 + o[base + F*j + 13]*6.0 > fuel: a = n
        r = e.step(a)
        if r[2] or r[3]: break
g = np.array(gaps); q = np.array(ratios)
print(f"{len(g)} (state, j) pairs; exact - bound [km/s]: mean {g.mean():.3f}, median {np.median(g):.3f}, p90 {np.percentile(g,90):.3f}, min {g.min():.4f}")
print(f"the bound says home is in reach after j in {home_ok} pairs; the exact transfer is not in {wrong} ({100*wrong/max(1,home_ok):.1f}%)")
print(f"exact / bound: median {np.median(q):.2f}, p10 {np.percentile(q,10):.2f}, p90 {np.percentile(q,90):.2f}")
