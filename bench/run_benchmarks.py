#!/usr/bin/env python3
"""Runs the irmocap benchmarks and writes BENCHMARKS.md at the repository root.

Builds nothing: build first with
  cmake -S . -B build-bench -G Ninja -DIRMOCAP_BUILD_TESTS=OFF -DIRMOCAP_BUILD_BENCH=ON
  cmake --build build-bench -j2
then run
  python3 bench/run_benchmarks.py [build-dir]      (default: <repo>/build-bench)

Runs irmocap_bench_detect, irmocap_bench_triangulate (--export to a temporary folder),
bench/triangulate_numpy.py on that folder, irmocap_bench_pipeline, irmocap_bench_track, irmocap_bench_skeleton,
bench/evaluate_labelling.py (real data, needs the installed package and ../shared/data/real),
bench/ui_overhead.py (needs the installed package, playwright and chromium; skipped otherwise) and
bench/calibration_vs_aniposelib.py (needs the installed package and aniposelib: pip install -r
bench/requirements.txt; skipped with a note in BENCHMARKS.md when aniposelib is missing); each prints markdown
tables, which are copied into BENCHMARKS.md together with the machine, the date and the exact
commands. The whole run takes about two minutes on a 2-core machine (--quick: seconds).
"""
import argparse
import datetime
import importlib.util
import os
import pathlib
import platform
import re
import shlex
import subprocess
import sys
import tempfile
import time

BENCH_DIR = pathlib.Path(__file__).resolve().parent
REPO = BENCH_DIR.parent


def sh(cmd):
    try:
        return subprocess.run(cmd, capture_output=True, text=True, check=False).stdout
    except OSError:
        return ""


def machine(build_dir):
    lscpu = sh(["lscpu"])
    field = lambda name: next((l.split(":", 1)[1].strip() for l in lscpu.splitlines() if l.startswith(name + ":")), "?")
    cache = {}
    cache_file = pathlib.Path(build_dir) / "CMakeCache.txt"
    if cache_file.exists():
        for line in cache_file.read_text().splitlines():
            m = re.match(r"(CMAKE_BUILD_TYPE|CMAKE_CXX_COMPILER|CMAKE_CXX_FLAGS_RELEASE):\w+=(.*)", line)
            if m:
                cache[m.group(1)] = m.group(2)
    compiler = cache.get("CMAKE_CXX_COMPILER", "c++")
    version = sh([compiler, "--version"]).splitlines()
    return {
        "cpu": field("Model name"),
        "cores": field("CPU(s)"),
        "threads_per_core": field("Thread(s) per core"),
        "kernel": sh(["uname", "-r"]).strip(),
        "compiler": version[0] if version else compiler,
        "build": f"{cache.get('CMAKE_BUILD_TYPE', '?')} ({cache.get('CMAKE_CXX_FLAGS_RELEASE', '')})",
        "python": platform.python_version(),
    }


def run(cmd, log):
    """Runs cmd, returns stdout; records the command and its wall time in `log`."""
    print("+", shlex.join(cmd), flush=True)
    t0 = time.monotonic()
    result = subprocess.run(cmd, capture_output=True, text=True)
    elapsed = time.monotonic() - t0
    if result.returncode != 0:
        sys.stderr.write(result.stdout + result.stderr)
        raise SystemExit(f"{cmd[0]} failed with exit code {result.returncode}")
    if result.stderr.strip():
        sys.stderr.write(result.stderr)
    log.append((shlex.join(cmd), elapsed))
    return result.stdout.strip()


def table_rows(text):
    """Markdown table rows (lists of cells), header and separator excluded."""
    rows = []
    for line in text.splitlines():
        if line.startswith("|") and not line.startswith("|---"):
            rows.append([c.strip() for c in line.strip().strip("|").split("|")])
    return rows


def detector_check(detect_out):
    speedups = {}
    for row in table_rows(detect_out):
        if len(row) >= 6 and row[1].isdigit():
            ours, base = float(row[2].split("/")[0]), float(row[3].split("/")[0])
            speedups[(row[0], row[1])] = (ours, base, base / ours)
    if ("640x480", "50") not in speedups:
        return "VGA, 50 blobs: row not found."
    ours, base, speedup = speedups[("640x480", "50")]
    verdict = "meets" if speedup >= 3.0 else "does NOT meet"
    text = (f"VGA, 50 blobs: irmocap {ours:.1f} us vs OpenCV (b) {base:.1f} us per frame = "
            f"**{speedup:.2f}x**, which {verdict} the 3x target.")
    below = [f"{size}/{n} blobs {s:.2f}x" for (size, n), (_, _, s) in speedups.items() if s < 3.0]
    text += " Configurations below 3x: " + (", ".join(below) if below else "none") + "."
    return text


def triangulate_summary(cpp_out, numpy_out):
    ours = {r[0]: float(r[1].split("/")[0]) for r in table_rows(cpp_out) if r[0].isdigit()}
    lin = {r[0]: float(r[2].split("/")[0]) for r in table_rows(cpp_out) if r[0].isdigit()}
    npy = {r[0]: float(r[2].split("/")[0]) for r in table_rows(numpy_out) if r[0].isdigit()}
    parts = []
    for n in sorted(ours, key=int):
        if n in npy:
            parts.append(f"{n} cameras: numpy DLT / irmocap = {npy[n] / ours[n]:.1f}x (full Triangulate), "
                         f"{npy[n] / lin[n]:.1f}x (linear step only)")
    return "; ".join(parts) + "."


def main():
    parser = argparse.ArgumentParser(description="Run the irmocap benchmarks and write BENCHMARKS.md")
    parser.add_argument("build_dir", nargs="?", default=str(REPO / "build-bench"))
    parser.add_argument("--quick", action="store_true", help="few repetitions (smoke test)")
    parser.add_argument("--output", default=str(REPO / "BENCHMARKS.md"))
    args = parser.parse_args()
    bin_dir = pathlib.Path(args.build_dir).resolve() / "bench"
    for name in ("detect", "triangulate", "pipeline", "track", "skeleton", "raw_capture", "stream_latency", "record"):
        if not (bin_dir / f"irmocap_bench_{name}").exists():
            raise SystemExit(f"{bin_dir}/irmocap_bench_{name} missing: build with -DIRMOCAP_BUILD_BENCH=ON first")
    quick = ["--quick"] if args.quick else []
    log = []
    started = datetime.datetime.now().astimezone()
    t0 = time.monotonic()

    detect_out = run([str(bin_dir / "irmocap_bench_detect"), *quick], log)
    with tempfile.TemporaryDirectory(prefix="irmocap_bench_tri_") as tri_dir:
        tri_out = run([str(bin_dir / "irmocap_bench_triangulate"), "--export", tri_dir, *quick], log)
        numpy_out = run([sys.executable, str(BENCH_DIR / "triangulate_numpy.py"), tri_dir, *quick], log)
    pipeline_out = run([str(bin_dir / "irmocap_bench_pipeline"), *quick], log)
    track_out = run([str(bin_dir / "irmocap_bench_track"), *quick], log)
    skeleton_out = run([str(bin_dir / "irmocap_bench_skeleton"), *quick], log)
    raw_capture_out = run([str(bin_dir / "irmocap_bench_raw_capture"), *quick], log)
    latency_out = run([str(bin_dir / "irmocap_bench_stream_latency"), *quick], log)
    record_out = run([str(bin_dir / "irmocap_bench_record"), *quick], log)
    labelling_out = run([sys.executable, str(BENCH_DIR / "evaluate_labelling.py"), "--seeds", "2" if quick else "8"], log)
    if importlib.util.find_spec("aniposelib") is not None:
        calibration_out = run([sys.executable, str(BENCH_DIR / "calibration_vs_aniposelib.py"), *quick], log)
    else:
        calibration_out = ("Skipped: aniposelib is not installed for this Python "
                           "(`pip install -r bench/requirements.txt`).")
    if importlib.util.find_spec("playwright") is not None and pathlib.Path("/usr/bin/chromium").exists():
        ui_out = run([sys.executable, str(BENCH_DIR / "ui_overhead.py"), *quick], log)
    else:
        ui_out = "Skipped: needs playwright (`pip install -r requirements-dev.txt`) and Debian's chromium."
    total = time.monotonic() - t0

    m = machine(args.build_dir)
    commands = "\n".join(f"{c}    # {s:.1f} s" for c, s in log)
    text = f"""# irmocap benchmarks

Generated by `bench/run_benchmarks.py` on {started:%Y-%m-%d %H:%M %Z} (total {total:.0f} s{", --quick" if quick else ""}).
Numbers are per call, median and p90 (nearest rank) over many timed calls after a warm-up,
`std::chrono::steady_clock` (C++) / `time.perf_counter` (Python). Single-threaded unless stated.

## Machine

| | |
|---|---|
| CPU | {m['cpu']} |
| cores | {m['cores']} (threads per core: {m['threads_per_core']}) |
| kernel | {m['kernel']} |
| compiler | {m['compiler']} |
| build | {m['build']} |
| Python | {m['python']} |

## Commands

```
cmake -S . -B {args.build_dir} -G Ninja -DIRMOCAP_BUILD_TESTS=OFF -DIRMOCAP_BUILD_BENCH=ON
cmake --build {args.build_dir} -j2
cd {os.getcwd()} && python3 {' '.join(shlex.quote(a) for a in sys.argv)}
```
which ran:
```
{commands}
```

## 1. Blob detection (`irmocap_bench_detect`)

(a) `irmocap::BlobDetector::Detect`; (b) OpenCV `threshold(THRESH_BINARY)` + `findContours(RETR_EXTERNAL,
CHAIN_APPROX_NONE)` + `moments(contour)` (binary outline centroid, the usual hobby pipeline);
(c) as (b) plus grey-level `moments` over each contour's bounding rect, weighted by
max(0, grey - threshold + 1) like irmocap. Same threshold (default 20) for all. RMS error against the
simulator truth `BlobTruth::pixel` over markers that are visible, fully inside the image and
`min_gap_px >= 3`; recall = such markers with a detection within 1.5 px. Speedup = (b) / (a), medians.
To profile one configuration alone: `perf record -e cpu-clock {args.build_dir}/bench/irmocap_bench_detect
--profile 640x480x50 --seconds 3`.

{detect_out}

**Check:** {detector_check(detect_out)}

## 2. Triangulation (`irmocap_bench_triangulate`, `triangulate_numpy.py`)

Same points and observations in both (exported by the C++ bench: `Rig::Save` -> `rig_N.toml`, read
with `tomllib`; observations in `obs_N.csv`).

{tri_out}

{numpy_out}

**Summary:** {triangulate_summary(tri_out, numpy_out)}

## 3. Whole pipeline (`irmocap_bench_pipeline`)

Session (detect + reconstruct) replaying a PNG session folder written with `WriteSyntheticSession`,
iterated with `Session::Next()`, unpaced. "memory" serves the same decoded pixels from RAM (no
decoding); "synthetic" renders frames on the fly (`SyntheticSource`); "decode only" drains the
`ReplaySource` without a pipeline. End-to-end frames/s is bounded by the slower of the source
thread and the pipeline thread. Baseline: the thesis' measured pipeline, **7.3-9.0 ms per frame,
20.5-21.1 frames/s in a session with 2 cameras (SYSTEM.md §9)**. That figure is from 2004 hardware
and (SYSTEM.md §2) a per-frame pipeline that also filtered the images and ran model recognition and
the MoCap module, so the ratio is indicative only. The pipeline thread and the source thread share
the machine's cores: under "replay" and "synthetic" the module times include that contention,
"memory" shows them nearly alone.

{pipeline_out}

## 4. Model recognition (`irmocap_bench_track`)

`ModelRecognizer::Recognize` on one core. Baseline: issue 3's target, 20 us per frame for two
models among 40 markers and 10 ghosts (the thesis gives no separate figure for its recognition).

{track_out}

## 5. Skeleton fitting (`irmocap_bench_skeleton`)

`SkeletonFitter` on one core: every step of SYSTEM.md §5 (issue 3's target: 30 us per frame for the
fit; the thesis' whole pipeline, MoCap module included, took 7.3-9.0 ms per frame).

{skeleton_out}

## 6. Labelling real recordings (`bench/evaluate_labelling.py`)

Issue 3's evaluation on the BTKData Plug-in-Gait walking trial (a Vicon recording none of us made),
read with ezc3d. The subject's models and distances come from the static trial only.
"Right": the joint took one of its true markers, or, with the marker hidden, took none or stands
in for it within 20 mm. A jump: a frame-to-frame move of a joint that differs from the true joint's
move by more than 50 mm.

{labelling_out}

## 7. Bundle adjustment vs aniposelib (`bench/calibration_vs_aniposelib.py`)

Issue: 4 cameras x 300 wand frames, time and final error side by side with aniposelib's bundle
adjustment (same 2D observations, same initial guess); target: irmocap >= 10x faster with equal or
lower error. Only the bundle adjustment is compared (not `calibrate_wand`'s initialisation).
Intrinsics fixed in both (aniposelib `only_extrinsics=True`), plain least squares in both
(aniposelib `loss='linear'`, irmocap `huber_px=1e6`). aniposelib leaves all seven gauge freedoms
free; irmocap holds camera 0's pose and camera 1's distance; hence the similarity alignment before
the camera-centre error.

{calibration_out}

## 8. RAW capture while the pipeline runs (`irmocap_bench_raw_capture`)

Issue 5: exporting 10 000 records while the pipeline runs adds no frame-time spike > 1 ms. A session
(detect, reconstruct, models, MoCap module) on the synthetic actor, rendered on the fly for the
thesis' two VGA cameras; run A without a capture, run B with a `RawCaptureModule` that collects the
records in memory and writes them on its own thread while the pipeline goes on. Frame time =
`FrameContext::pipeline_ns` (every module of the frame).

{raw_capture_out}

## 9. Streaming latency (`irmocap_bench_stream_latency`)

Issue 5: from the end of the skeleton module to the client's receive, p99 <= 1 ms on loopback at
240 frames/s with 4 clients, for every protocol. Frames of the fitted synthetic actor are published
at 240 Hz (the time stamped where the StreamModule runs, just after the MoCap module); the servers
send from their own threads; 4 client threads per protocol receive and decode the frame number.
Same host steady clock. The clients are served as in a studio: VMC pushes to 4 configured targets
(one sender each); NatNet is one unicast server with 4 clients that sent NAT_CONNECT (and
keep-alives); VRPN is one server with 4 TCP clients after the cookie exchange, and a frame counts as
received when its frame message and all its pose messages are read.

{latency_out}

## 10. Recording while tracking (`irmocap_bench_record`)

Issue 6: 2 x VGA and 4 x 1280x1024 Mono8 at 120 frames/s recorded losslessly while tracking runs,
with 0 dropped frames on this 2-core machine. A live-like source serves 24 frame sets rendered
beforehand by the simulator, looped and paced at 120 frames/s with a live source's drop policy (the
simulator cannot render 4 x 1280x1024 at that rate here); a Session runs detection and reconstruction
and a `RecordModule` (Recorder: bounded queue of 24 frame sets, one writer thread per camera, at most
one per core) writes the session folder to the temp disk. Writer CPU = CPU time of the writer thread
(CLOCK_THREAD_CPUTIME_ID) over its cameras and the wall time. "png adaptive" is the default: PNG at
libdeflate level 1, stored uncompressed while a writer is more than half the queue behind.

{record_out}

## 11. Web UI overhead (`bench/ui_overhead.py`)

Issue 7: the studio (`irmocap ui`) keeps up with a 240 fps replay without slowing the pipeline: the
pipeline's frame time with a browser connected within 5 % of without. The same paced replay of the
synthetic actor (detect, reconstruct, models, MoCap module) without and with the UI server sampling
at 30 Hz for one client (a plain WebSocket client, or a headless Chromium that draws both camera
views and the 3D scene); runs alternate (A C B D, ..., A) so that other load on the machine falls on
all, and each UI run is compared with the no-UI runs on either side of it (paired). Frame time =
`FrameContext.pipeline_ms`.

{ui_out}
"""
    pathlib.Path(args.output).write_text(text)
    print(f"wrote {args.output} ({total:.0f} s)")


if __name__ == "__main__":
    main()
