"""scripts/table1.py: the paper's Table I form from an episodes.csv written here."""
import pathlib
import subprocess

SCRIPT = pathlib.Path(__file__).resolve().parents[2] / "scripts" / "table1.py"


def test_table1_average_max_min_of_one_case(tmp_path):
    rows = ["strategy,case,trial,debris_visited"]
    rows += [f"rl-rl,0,{t},{v}" for t, v in enumerate([30, 31, 29, 31])]
    rows += [f"rl-rl,1,{t},{v}" for t, v in enumerate([10, 10, 10, 10])]
    rows += [f"greedy-greedy,0,{t},{v}" for t, v in enumerate([19, 23, 17, 18])]
    rows += [f"greedy-greedy,1,{t},{v}" for t, v in enumerate([5, 5, 5, 5])]
    p = tmp_path / "episodes.csv"
    p.write_text("\n".join(rows) + "\n")
    out = subprocess.run(["/usr/bin/python3", str(SCRIPT), str(p), "0"], capture_output=True, text=True,
                         check=True).stdout
    assert "| RL all | 30.2 | 31 | 29 | 4 | 20.12 |" in out, out
    assert "| Greedy + Greedy | 19.2 | 23 | 17 | 4 | 12.12 |" in out, out
    assert out.index("RL all") < out.index("Greedy + Greedy")
    bad = subprocess.run(["/usr/bin/python3", str(SCRIPT), str(p), "7"], capture_output=True, text=True)
    assert bad.returncode != 0 and "case 7" in bad.stderr
