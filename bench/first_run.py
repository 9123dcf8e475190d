"""A newcomer's first run, timed: README command A (`bash scripts/demo.sh`) and the build part of
command B (`bash scripts/test.sh` up to its tests) on fresh clones of two revisions, side by side,
on this machine with the Debian packages present (issue 17). Where the build's time goes comes
from each tree's ninja log.

    .venv/bin/python bench/first_run.py --baseline ae3fedf --candidate HEAD

Each run clones the revision into a new folder, so nothing is shared but pip's download cache.
The test build runs test.sh with ctest replaced by a no-op and pytest collecting only, so it
measures installing, configuring and building, not the tests. Run it on a quiet machine: it
times wall clock.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def run_timed(command: list[str], cwd: Path, env: dict | None = None) -> tuple[float, float, str]:
    """Wall seconds, CPU seconds (user + sys of the command's children) and the output."""
    before = os.times()
    started = time.perf_counter()
    result = subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - started
    after = os.times()
    cpu = (after.children_user - before.children_user) + (after.children_system - before.children_system)
    if result.returncode != 0:
        sys.exit(f"{' '.join(command)} in {cwd} failed ({result.returncode}):\n{result.stdout[-3000:]}\n"
                 f"{result.stderr[-3000:]}")
    return wall, cpu, result.stdout + result.stderr


def component(output: str) -> str:
    """'cpp/irmocap/calibrate/CMakeFiles/...' -> 'calibrate'; bindings, tests, bench, fuzz."""
    match = re.match(r"(?:cpp/irmocap/(\w+)|(bindings)|tests/(cpp|fuzz)|(bench))/", output)
    if match is None:
        return "other"
    return next(g for g in match.groups() if g)


def ninja_summary(build_dirs: list[Path]) -> tuple[float, dict[str, float]]:
    """Wall of the build (first start to last end) and each component's summed job time."""
    wall, per_component = 0.0, defaultdict(float)
    for build in build_dirs:
        log = build / ".ninja_log"
        if not log.exists():
            continue
        rows = [line.split("\t") for line in log.read_text().splitlines()[1:] if line.count("\t") >= 3]
        starts, ends = [int(r[0]) for r in rows], [int(r[1]) for r in rows]
        wall += (max(ends) - min(starts)) / 1000.0 if rows else 0.0
        for start, end, _, output, *_ in rows:
            per_component[component(output)] += (int(end) - int(start)) / 1000.0
    return wall, dict(per_component)


def fresh_clone(revision: str, root: Path, name: str) -> Path:
    folder = root / name
    subprocess.run(["git", "clone", "-q", str(REPO), str(folder)], check=True)
    subprocess.run(["git", "-C", str(folder), "checkout", "-q", revision], check=True)
    return folder


def shims(root: Path) -> Path:
    """A folder whose `ctest` does nothing: test.sh then builds but runs no C++ test."""
    folder = root / "shims"
    folder.mkdir(exist_ok=True)
    ctest = folder / "ctest"
    ctest.write_text("#!/bin/sh\nexit 0\n")
    ctest.chmod(0o755)
    return folder


def measure(revision: str, root: Path) -> dict:
    label = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", revision], check=True,
                           capture_output=True, text=True).stdout.strip()
    demo = fresh_clone(revision, root, f"demo-{label}")
    demo_wall, demo_cpu, demo_out = run_timed(["bash", "scripts/demo.sh"], demo)
    demo_build_wall, demo_parts = ninja_summary(sorted((demo / "build").glob("*")))
    test = fresh_clone(revision, root, f"test-{label}")
    env = dict(os.environ, PATH=f"{shims(root)}:{os.environ['PATH']}", PYTEST_ADDOPTS="--collect-only -q")
    test_wall, test_cpu, _ = run_timed(["bash", "scripts/test.sh"], test, env)
    test_build_wall, test_parts = ninja_summary(sorted((test / "build").glob("*")))
    return {"revision": label, "demo_wall": demo_wall, "demo_cpu": demo_cpu, "demo_build_wall": demo_build_wall,
            "demo_parts": demo_parts, "demo_progress_lines": len(re.findall(r"^\s*\[\d+/\d+\]", demo_out, re.M)),
            "test_wall": test_wall, "test_cpu": test_cpu, "test_build_wall": test_build_wall,
            "test_parts": test_parts, "test_trees": len(list((test / "build").glob("*/.ninja_log")))}


def report(results: list[dict]) -> str:
    lines = ["| | " + " | ".join(r["revision"] for r in results) + " |", "|---|" + "---:|" * len(results)]
    rows = [
        ("`scripts/demo.sh`, wall s", "demo_wall", "{:.0f}"),
        ("  its CPU s (user + sys)", "demo_cpu", "{:.0f}"),
        ("  of the wall: the C++ build (ninja) s", "demo_build_wall", "{:.0f}"),
        ("  build progress lines shown", "demo_progress_lines", "{}"),
        ("`scripts/test.sh` up to its tests, wall s", "test_wall", "{:.0f}"),
        ("  its CPU s", "test_cpu", "{:.0f}"),
        ("  of the wall: C++ builds (ninja) s", "test_build_wall", "{:.0f}"),
        ("  build trees compiled", "test_trees", "{}"),
    ]
    for title, key, fmt in rows:
        lines.append(f"| {title} | " + " | ".join(fmt.format(r[key]) for r in results) + " |")
    lines.append("")
    lines.append("Summed ninja job time per component, s (jobs overlap: ninja runs cores + 2 at once):")
    lines.append("")
    names = sorted({name for r in results for name in (*r["demo_parts"], *r["test_parts"])})
    lines.append("| component | " + " | ".join(f"demo {r['revision']} | test {r['revision']}" for r in results) + " |")
    lines.append("|---|" + "---:|---:|" * len(results))
    for name in names:
        cells = []
        for r in results:
            cells += [f"{r['demo_parts'].get(name, 0.0):.0f}", f"{r['test_parts'].get(name, 0.0):.0f}"]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--baseline", required=True, help="the revision to compare with (e.g. ae3fedf)")
    parser.add_argument("--candidate", default="HEAD")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="irmocap-first-run-") as work:
        results = [measure(revision, Path(work)) for revision in (args.baseline, args.candidate)]
    print(f"machine: {os.cpu_count()} cores; {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
    print(report(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
