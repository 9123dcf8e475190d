"""Peak memory of every reader against the size of its input (issue 16: below 8 N + 64 MB).

Each reader runs in a child process of its own -- the fuzz target's standalone build
(build/cpp/tests/fuzz/fuzz_<reader>, GCC) on one file -- and its peak resident memory
(ru_maxrss) less that of the same program on an empty input is the reader's. Inputs: the fuzz
corpus, and large files made here, valid and pathological (millions of empty lines or tabs,
huge counts in small files). Prints a markdown table for RELIABILITY.md.

    .venv/bin/python bench/reader_memory.py build/cpp
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
LIMIT_S = 10.0


def peak_rss_bytes(program: Path, path: Path) -> tuple[int, float, int]:
    """(peak RSS in bytes, seconds, exit status) of `program path`, killed after LIMIT_S (status
    -9). The program reports its own VmHWM: a child's ru_maxrss would count this parent's memory
    at the fork."""
    started = time.monotonic()
    try:
        result = subprocess.run([str(program), str(path)], capture_output=True, text=True, timeout=LIMIT_S,
                                env={**os.environ, "IRMOCAP_FUZZ_REPORT_RSS": "1"})
    except subprocess.TimeoutExpired:
        return 0, LIMIT_S, -9
    seconds = time.monotonic() - started
    peak = 0
    for line in result.stdout.splitlines():
        if line.startswith("VmHWM:"):
            peak = int(line.split()[1]) * 1024
    return peak, seconds, result.returncode


def large_inputs(tmp: Path) -> dict[str, list[Path]]:
    import irmocap
    from irmocap import simulate
    out: dict[str, list[Path]] = {}
    rng = np.random.default_rng(1)
    positions = rng.uniform(-1000, 1000, size=(20000, 60, 3))
    irmocap.write_c3d(tmp / "big.c3d", [f"M{i}" for i in range(60)], positions, 100.0)
    out["c3d"] = [tmp / "big.c3d"]
    irmocap.write_trc(tmp / "big.trc", [f"M{i}" for i in range(60)], positions[:5000], 100.0)
    (tmp / "newlines.trc").write_bytes((tmp / "big.trc").read_bytes()[:400].split(b"\n1\t")[0] + b"\n" * 20_000_000)
    (tmp / "tabs.trc").write_bytes(b"PathFileType\t4\n" + b"\t" * 3_000_000 + b"\n" + b"\t" * 3_000_000 + b"\n" +
                                   b"a\t\t" * 1_000_000 + b"\n\n" + b"1\t" * 5_000_000)
    out["trc"] = [tmp / "big.trc", tmp / "newlines.trc", tmp / "tabs.trc"]
    irmocap.write_csm(tmp / "big.csm", [f"M{i}" for i in range(60)], positions[:5000], 100.0)
    (tmp / "newlines.csm").write_bytes(b"\n" * 20_000_000)
    out["csm"] = [tmp / "big.csm", tmp / "newlines.csm"]
    (tmp / "big.raw").write_bytes(b"100000\n" + b"1.5 2.5 3.5\n" * 2_000_000)
    (tmp / "count.raw").write_bytes(b"4000000000\n" + b"1 2 3\n" * 20)
    out["raw"] = [tmp / "big.raw", tmp / "count.raw"]
    simulate.thesis_rig(2).save(tmp / "rig.toml")
    text = (tmp / "rig.toml").read_text()
    (tmp / "many.toml").write_text(text + "".join(text.split("\n", 1)[1].replace('"cam', f'"c{i}cam') for i in range(2000)))
    out["rig"] = [tmp / "many.toml"]
    return out


def main() -> None:
    build = Path(sys.argv[1] if len(sys.argv) > 1 else "build/cpp").resolve()
    targets = ["c3d", "trc", "csm", "raw", "rig", "models", "mocap", "session", "natnet_request", "vrpn_messages"]
    rows = []
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        (tmp / "empty").write_bytes(b"")
        large = large_inputs(tmp)
        for target in targets:
            program = build / "tests" / "fuzz" / f"fuzz_{target}"
            base, _, _ = peak_rss_bytes(program, tmp / "empty")
            inputs = sorted((REPO / "tests" / "fuzz" / "corpus" / target).iterdir()) + large.get(target, [])
            worst_ratio, worst = 0.0, None
            for path in inputs:
                size = path.stat().st_size
                rss, seconds, status = peak_rss_bytes(program, path)
                used = max(0, rss - base)
                bound = 8 * size + (64 << 20)
                ratio = used / bound
                if ratio >= worst_ratio:
                    worst_ratio, worst = ratio, (path.name, size, used, seconds, status)
                if status != 0 or used > bound:
                    print(f"FAIL {target} {path.name}: {size} bytes -> {used / 2**20:.1f} MB, {seconds:.2f} s, "
                          f"exit {status}", file=sys.stderr)
            name, size, used, seconds, status = worst
            rows.append((target, len(inputs), name, size, used, seconds, worst_ratio))
    print("| reader | inputs | worst input | its size | reader's peak | time | peak / (8 N + 64 MB) |")
    print("|---|---:|---|---:|---:|---:|---:|")
    for target, count, name, size, used, seconds, ratio in rows:
        print(f"| {target} | {count} | {name} | {size / 2**20:.2f} MB | {used / 2**20:.1f} MB | {seconds:.2f} s | "
              f"{ratio:.2f} |")


if __name__ == "__main__":
    main()
