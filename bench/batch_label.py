#!/usr/bin/env python3
"""`irmocap batch label` against the same takes labelled one after another (issue 18, item 4).

An archive of one subject: 8 takes made from the real Plug-in-Gait walks of ANTO_M
(../shared/data/real, PiG_Motion-FlatFoot-One and -Hole in turn), the walk repeated --repeat times,
its labels stripped, every frame shuffled, 0.3 mm noise, 5 % of the markers hidden and 2 ghosts a
frame (evaluation.corrupt_trial, a seed per take); plus one broken file. The actor is taught from the subject's static trial. Then, with wall clocks:

- sequential: `irmocap label TAKE --out ...` for each take, one process after another (a shell loop);
- batch: `irmocap batch label TAKES... --workers W --out DIR` (a local cluster, its start included),
  with 1 worker and with W.

Checks that the batch wrote the very bytes of the single runs and listed the broken take, and
prints a markdown table.

  python3 bench/batch_label.py [--data ../shared/data/real] [--repeat 8] [--workers 2] [--runs 3]
"""
import argparse
import pathlib
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np

import irmocap
from irmocap import evaluation, plug_in_gait
from irmocap.labelled_trial import read_labelled_trial

REPO = pathlib.Path(__file__).resolve().parent.parent
WALKS = ["PiG_Motion-FlatFoot-One.c3d", "PiG_Motion-FlatFoot-Hole.c3d"]
IRMOCAP = [sys.executable, "-c", "import sys; from irmocap.cli import main; sys.exit(main())"]


def make_takes(data: pathlib.Path, folder: pathlib.Path, count: int, repeat: int) -> list[pathlib.Path]:
    static = read_labelled_trial(data / "PiG_Calibration-FlatFoot-One.c3d")
    columns = [static.labels.index(m) for m in plug_in_gait.MARKERS]
    models, config = plug_in_gait.teach_from_static(plug_in_gait.MARKERS, static.positions_mm[0][columns])
    irmocap.save_models(folder / "models.toml", models)
    config.save(folder / "subject.mocap")
    takes = []
    for k in range(count):
        walk = read_labelled_trial(data / WALKS[k % len(WALKS)])
        points = np.tile(walk.positions_mm[:, [walk.labels.index(m) for m in plug_in_gait.MARKERS]], (repeat, 1, 1))
        points, _ = evaluation.corrupt_trial(points, np.random.default_rng(k), noise_mm=0.3, hide_fraction=0.05,
                                             ghosts_per_frame=2)
        takes.append(folder / f"take{k}.c3d")
        irmocap.write_c3d(takes[-1], [f"M{i}" for i in range(points.shape[1])], points, 100.0)
    return takes


def children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)  # every process waited for, with their own children
    return usage.ru_utime + usage.ru_stime


def timed(command: list[str]) -> tuple[float, float, subprocess.CompletedProcess]:
    """(wall s, CPU s of the command and its processes, what it did)."""
    started, cpu = time.perf_counter(), children_cpu_s()
    done = subprocess.run(command, capture_output=True, text=True)
    return time.perf_counter() - started, children_cpu_s() - cpu, done


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", type=pathlib.Path, default=REPO.parent / "shared/data/real")
    parser.add_argument("--takes", type=int, default=8)
    parser.add_argument("--repeat", type=int, default=8, help="the walk this many times in a row per take")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--runs", type=int, default=3, help="each timing is the best of this many runs")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = pathlib.Path(tmp)
        takes = make_takes(args.data, folder, args.takes, args.repeat)
        broken = folder / "broken.c3d"
        broken.write_bytes(b"not a c3d file" * 8)
        actor = ["--models", str(folder / "models.toml"), "--mocap", str(folder / "subject.mocap")]
        frames = sum(len(irmocap.read_c3d(t)["positions_mm"]) for t in takes)
        alone = folder / "alone"
        alone.mkdir()
        sequential_s, batch_s, cpu_s = (float("inf"), float("inf")), {}, {}
        for _ in range(args.runs):
            loop_s = loop_cpu_s = 0.0
            for take in [*takes, broken]:
                seconds, cpu, done = timed([*IRMOCAP, "label", str(take), *actor, "--out",
                                            str(alone / f"{take.stem}.bvh"), "--overwrite"])
                loop_s += seconds
                loop_cpu_s += cpu
                assert done.returncode == (1 if take == broken else 0), done.stdout + done.stderr
            sequential_s = min(sequential_s, (loop_s, loop_cpu_s))
            for workers in sorted({1, args.workers}):
                out = folder / f"batch{workers}"
                seconds, cpu, done = timed([*IRMOCAP, "batch", "label", *map(str, [*takes, broken]), *actor,
                                            "--out", str(out), "--workers", str(workers), "--overwrite"])
                batch_s[workers] = min(batch_s.get(workers, (float("inf"), 0.0)), (seconds, cpu))
                assert done.returncode == 1 and f"1 of {len(takes) + 1} takes failed: broken" in done.stdout, \
                    done.stdout + done.stderr
                same = all((out / f"{t.stem}.bvh").read_bytes() == (alone / f"{t.stem}.bvh").read_bytes()
                           for t in takes)
                assert same, "the batch's files differ from the single runs'"
    print(f"{args.takes} takes ({frames} frames, {frames // args.takes} per take) + 1 broken, "
          f"{args.workers} workers; the batch's {args.takes} BVH files equal the single runs' byte for byte, "
          f"the broken take listed with its error; best of {args.runs} runs.\n")
    print("| run | wall s | frames/s | CPU s |")
    print("|---|---|---|---|")
    print(f"| sequential: `irmocap label` x {args.takes + 1}, one after another | {sequential_s[0]:.1f} | "
          f"{frames / sequential_s[0]:.0f} | {sequential_s[1]:.1f} |")
    for workers, (seconds, cpu) in batch_s.items():
        print(f"| `irmocap batch label --workers {workers}` (cluster start included) | {seconds:.1f} | "
              f"{frames / seconds:.0f} | {cpu:.1f} |")
    best = batch_s[args.workers][0]
    print(f"\nspeed-up of the batch on {args.workers} workers: {sequential_s[0] / best:.2f}x against "
          f"the sequential runs, {batch_s[1][0] / best:.2f}x against 1 worker")

if __name__ == "__main__":
    main()
