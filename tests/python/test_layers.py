"""The layering check (scripts/check_layers.py) on the tree, and on a tree made to break it."""
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "check_layers.py"


def run(root):
    return subprocess.run([sys.executable, str(SCRIPT), str(root)], capture_output=True, text=True)


def test_the_tree_has_no_upward_include():
    r = run(ROOT)
    assert r.returncode == 0, r.stdout


def test_an_upward_include_is_found(tmp_path):
    (tmp_path / "include" / "kessler" / "util").mkdir(parents=True)
    (tmp_path / "include" / "kessler" / "eval").mkdir(parents=True)
    (tmp_path / "include" / "kessler" / "eval" / "e.hpp").write_text('#include "kessler/util/u.hpp"\n')
    (tmp_path / "include" / "kessler" / "util" / "u.hpp").write_text('#pragma once\n#include "kessler/eval/e.hpp"\n')
    r = run(tmp_path)
    assert r.returncode == 1
    assert "include/kessler/util/u.hpp:2: layer 'util' includes higher layer 'eval'" in r.stdout
    assert "e.hpp" not in r.stdout.replace("kessler/eval/e.hpp", "")  # the downward include is fine


def test_an_unknown_layer_is_named(tmp_path):
    (tmp_path / "src" / "gui").mkdir(parents=True)
    (tmp_path / "src" / "gui" / "w.cpp").write_text("int x;\n")
    r = run(tmp_path)
    assert r.returncode == 1
    assert "folder 'gui' is not a known layer" in r.stdout
