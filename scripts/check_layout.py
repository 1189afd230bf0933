#!/usr/bin/env python3
"""Check the workspace's shape (issue 22), from `cargo metadata` and the source files.

- Layering: the I/O core depends on no imutraj crate; the shared numerics only on the core;
  each stage crate only on the core and the numerics; the simulator also on the stages whose
  validation harnesses it holds (trajopt, segment); the figures on score; no tool on the facade `imutraj`.
- A tool's main.rs only maps flags: at most 150 lines.
- A library file over 600 lines says why in its module doc (a `//!` line naming the
  600-line limit, e.g. "Over 600 lines because …").
Prints one line per finding and a closing `layout: N passed, M failed`; exits 1 on a finding.
Standard library only (CI runs it under `make lint`).
"""
import json
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
CORE, MATH = "imutraj-core", "imutraj-math"
STAGES = ["calib", "align", "segment", "orient", "zupt", "trajopt", "score", "import"]
ALLOWED = {CORE: set(), MATH: {CORE}}
ALLOWED.update({f"imutraj-{s}": {CORE, MATH} for s in STAGES})
ALLOWED["imutraj-sim"] = {CORE, MATH, "imutraj-trajopt", "imutraj-segment"}
ALLOWED["imutraj-plot"] = {CORE, MATH, "imutraj-score"}
MAIN_MAX, LIB_MAX = 150, 600


def main() -> int:
    meta = json.loads(subprocess.run(
        ["cargo", "metadata", "--format-version", "1", "--no-deps", "--locked"],
        cwd=ROOT, check=True, capture_output=True, text=True).stdout)
    failed, passed = [], 0
    for pkg in meta["packages"]:
        name = pkg["name"]
        # Normal dependencies only: a stage's tests may simulate (imutraj-sim as a dev-dependency).
        deps = {d["name"] for d in pkg["dependencies"]
                if d["name"].startswith("imutraj") and d["kind"] is None}
        is_tool = "/tools/" in pkg["manifest_path"]
        if name in ALLOWED:
            bad = deps - ALLOWED[name]
        elif is_tool:
            bad = deps & {"imutraj"}
        else:
            bad = set()
        if bad:
            failed.append(f"layering: {name} depends on {', '.join(sorted(bad))}")
        else:
            passed += 1
    for main_rs in sorted(ROOT.glob("tools/*/src/main.rs")):
        n = len(main_rs.read_text().splitlines())
        if n > MAIN_MAX:
            failed.append(f"main: {main_rs.relative_to(ROOT)} has {n} lines (at most {MAIN_MAX})")
        else:
            passed += 1
    for src in sorted(ROOT.glob("lib/*/src/**/*.rs")):
        text = src.read_text()
        n = len(text.splitlines())
        doc = " ".join(l[3:] for l in text.splitlines() if l.startswith("//!"))
        if n > LIB_MAX and f"{LIB_MAX} lines" not in doc:
            failed.append(f"size: {src.relative_to(ROOT)} has {n} lines and its module doc "
                          f"does not say why it is over {LIB_MAX}")
        else:
            passed += 1
    for f in failed:
        print(f)
    print(f"layout: {passed} passed, {len(failed)} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
