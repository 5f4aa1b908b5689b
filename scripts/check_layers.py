#!/usr/bin/env python3
"""Fails when a file of a lower layer includes a header of a higher one.

Layers, lowest first: util <- astro <- mission <- env <- plan <- eval <- learn. A file in
include/kessler/LAYER/ or src/LAYER/ may include headers of its own layer and the layers below.
apps/ and python/ sit on top and may include anything.

    scripts/check_layers.py [ROOT]     (default: the repository root)
"""
import pathlib
import re
import sys

LAYERS = ["util", "astro", "mission", "env", "plan", "eval", "learn"]
INCLUDE = re.compile(r'^\s*#\s*include\s+"kessler/([a-z_]+)/[^"]+"', re.M)


def violations(root: pathlib.Path):
    out = []
    for base in (root / "include" / "kessler", root / "src"):
        if not base.is_dir():
            continue
        for path in sorted(base.rglob("*")):
            if path.suffix not in (".hpp", ".cpp", ".h"):
                continue
            layer = path.relative_to(base).parts[0]
            if layer not in LAYERS:
                out.append(f"{path.relative_to(root)}: folder '{layer}' is not a known layer ({', '.join(LAYERS)})")
                continue
            text = path.read_text(encoding="utf-8")
            for m in INCLUDE.finditer(text):
                target = m.group(1)
                line = text.count("\n", 0, m.start()) + 1
                if target not in LAYERS:
                    out.append(f"{path.relative_to(root)}:{line}: includes unknown layer '{target}'")
                elif LAYERS.index(target) > LAYERS.index(layer):
                    out.append(f"{path.relative_to(root)}:{line}: layer '{layer}' includes higher layer '{target}'")
    return out


def main(argv):
    root = pathlib.Path(argv[1]) if len(argv) > 1 else pathlib.Path(__file__).resolve().parent.parent
    bad = violations(root)
    for v in bad:
        print(v)
    print(f"layers: {len(bad)} violation(s)")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
