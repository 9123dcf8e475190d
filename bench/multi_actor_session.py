"""Pipeline time per frame of a Session with one actor and with two (issue 20, item 1): the same
rendered take (two synthetic actors walking side by side 1 m apart, the thesis' three cameras),
replayed with `actors=[a]` and with `actors=[a, b]`, and with the single-actor path (`mocap=`).

    python bench/multi_actor_session.py [--frames 300] [--repeats 3]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import irmocap
from irmocap import simulate

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "python"))
from test_multi_actor_session import APART_MM, models_of_b, shift_back_of_b  # noqa: E402


def render(folder: Path, frames: int, fps: float) -> None:
    a = irmocap.SyntheticActor(start_mm=(-500.0, -APART_MM / 2, 0.0))
    b = irmocap.SyntheticActor(start_mm=(-500.0, APART_MM / 2, 0.0))
    vest = b.models()[1]
    positions = []
    for f in range(frames):
        # Walk for 2 s, then back to the start: the actors stay in the cameras' view.
        t_s = (f % int(2 * fps)) / fps
        pa, pb = a.pose("walking", t_s), b.pose("walking", t_s)
        positions.append(np.vstack([pa["markers_mm"], shift_back_of_b(pb["markers_mm"], pb["labels"], vest)]))
    irmocap.render_session(folder / "rec", simulate.thesis_rig(3), np.stack(positions), fps)
    irmocap.save_models(folder / "a.toml", a.models())
    irmocap.save_models(folder / "b.toml", models_of_b(b))
    a.config().save(folder / "a.mocap")
    b.config().save(folder / "b.mocap")


def run(folder: Path, **session) -> dict:
    pipeline, mocap, fitted = [], [], {}
    started = time.perf_counter()
    with irmocap.Session(source=f"replay:{folder / 'rec'}", **session) as s:
        for fc in s:
            pipeline.append(fc.pipeline_ms)
            mocap.append(fc.timings_ms.get("mocap", 0.0) + fc.timings_ms.get("track", 0.0))
            for name, fit in fc.skeleton_fits.items():
                fitted[name] = fitted.get(name, 0) + int(fit.fitted)
    return {"frames": len(pipeline), "wall_s": time.perf_counter() - started,
            "pipeline_median": np.median(pipeline), "pipeline_p99": np.percentile(pipeline, 99),
            "mocap_median": np.median(mocap), "mocap_p99": np.percentile(mocap, 99), "fitted": fitted}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=300)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        render(folder, args.frames, 60.0)
        a = ("a", folder / "a.toml", folder / "a.mocap")
        b = ("b", folder / "b.toml", folder / "b.mocap")
        cases = {"mocap= (one actor, today's path)": {"models": folder / "a.toml", "mocap": folder / "a.mocap"},
                 "actors=[a]": {"actors": [a]}, "actors=[a, b]": {"actors": [a, b]}}
        print(f"{args.frames} frames, 3 cameras, two actors in view; best of {args.repeats} runs (median ms)")
        print("| session | pipeline ms median / p99 | mocap stage ms median / p99 | fitted frames |")
        print("|---|---|---|---|")
        for label, session in cases.items():
            runs = [run(folder, **session) for _ in range(args.repeats)]
            best = min(runs, key=lambda r: r["pipeline_median"])
            fitted = ", ".join(f"{name} {count}" for name, count in best["fitted"].items())
            print(f"| {label} | {best['pipeline_median']:.3f} / {best['pipeline_p99']:.3f} | "
                  f"{best['mocap_median']:.3f} / {best['mocap_p99']:.3f} | {fitted} |")


if __name__ == "__main__":
    main()
