"""scripts/paired.py: paired differences by (case, trial) on a hand-made pair of episode files."""
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))
import paired  # noqa: E402

HEADER = "strategy,case,trial,scenario_seed,hazard_seed,debris_visited\n"


def write(path, rows):
    path.write_text(HEADER + "".join(f"{s},{c},{t},{1000000 + c},{c * 10 + t},{d}\n" for s, c, t, d in rows))


def compare_file(f, rows):
    """Writes rows (strategy, case, trial, debris) to f and compares strategy a with b."""
    write(f, rows)
    _, a = paired.load(f"{f}:a")
    _, b = paired.load(f"{f}:b")
    return paired.compare(a, b)


def test_counts_and_t_statistic_by_hand(tmp_path):
    f = tmp_path / "e.csv"
    # case 0: a - b = +1, +1; case 1: 0, +2 -> mean +1; case 2: -1, -1
    r = compare_file(f, [("a", 0, 0, 5), ("a", 0, 1, 6), ("b", 0, 0, 4), ("b", 0, 1, 5),
                         ("a", 1, 0, 3), ("a", 1, 1, 7), ("b", 1, 0, 3), ("b", 1, 1, 5),
                         ("a", 2, 0, 2), ("a", 2, 1, 2), ("b", 2, 0, 3), ("b", 2, 1, 3)])
    assert (r["cases"], r["better"], r["worse"], r["equal"]) == (3, 2, 1, 0)
    assert r["diff"] == pytest.approx(1 / 3)
    # per-case differences 1, 1, -1: sd = sqrt(((2/3)^2 * 2 + (4/3)^2) / 2) = 2/sqrt(3)
    assert r["t"] == pytest.approx((1 / 3) / ((2 / 3 ** 0.5) / 3 ** 0.5))


def test_different_hazard_seeds_are_refused(tmp_path):
    f, g = tmp_path / "a.csv", tmp_path / "b.csv"
    write(f, [("a", 0, 0, 5)])
    g.write_text(HEADER + "b,0,0,1000000,999,4\n")
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "paired.py"), f"{f}:a", f"{g}:b"], capture_output=True, text=True)
    assert r.returncode != 0 and "common random numbers" in r.stderr


def test_per_case_ratios_by_hand(tmp_path):
    f = tmp_path / "e.csv"
    # per-case means: case 0 a 6 / b 4 (1.5), case 1 a 4 / b 4 (1.0), case 2 a 3 / b 3.5 (6/7)
    r = compare_file(f, [("a", 0, 0, 5), ("a", 0, 1, 7), ("b", 0, 0, 4), ("b", 0, 1, 4),
                         ("a", 1, 0, 4), ("a", 1, 1, 4), ("b", 1, 0, 3), ("b", 1, 1, 5),
                         ("a", 2, 0, 3), ("a", 2, 1, 3), ("b", 2, 0, 3), ("b", 2, 1, 4)])
    assert r["case_means"] == {0: (6.0, 4.0), 1: (4.0, 4.0), 2: (3.0, 3.5)}
    # numpy's linear quantile of [6/7, 1, 1.5]: q25 halfway between 6/7 and 1
    assert paired.quantile([1.5, 1.0, 6 / 7], 0.25) == pytest.approx((6 / 7 + 1) / 2)
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "paired.py"), f"{f}:a", f"{f}:b", "--per-case"],
                         capture_output=True, text=True, check=True).stdout
    assert "min 0.857, q25 0.929, median 1.000, q75 1.250, max 1.500" in out
    assert "cases >= 1.0: 2, >= 1.3: 1, >= 1.58: 0" in out
    assert "case 2: 3.00 vs 3.50 ratio 0.857" in out
