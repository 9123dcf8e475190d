#!/usr/bin/env python3
"""Issue 7: the web UI keeps up with a 240 fps replay without slowing the pipeline.

The same replay (the synthetic actor walking in front of the thesis' two VGA cameras, detect +
reconstruct + models + MoCap module, paced at 240 frames/s) runs without and with the studio:
its server sampling frames at 30 Hz for one connected headless Chromium that draws the camera
views and the 3D scene. The runs alternate (A B A B ...) so that load from other processes on a
shared machine falls on both. Reported side by side: the pipeline time per frame
(FrameContext.pipeline_ms, median and p90), frames/s, frames the source dropped, and what the
browser got. Target: the median pipeline time with the UI within 5 % of without.

    python3 bench/ui_overhead.py [--frames 1200] [--repeats 2] [--markdown]

Needs the installed package (pip install .), aiohttp, playwright and Debian's chromium.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import irmocap
from irmocap import simulate
from irmocap.ui import BackgroundStudio, SessionRunner, SessionSpec, StudioServer

CHROMIUM = "/usr/bin/chromium"
LAUNCH_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
               "--no-first-run", "--disable-sync", "--use-gl=swiftshader", "--enable-unsafe-swiftshader"]
FPS = 240.0


def render_take(folder: Path, frames: int) -> Path:
    """Rendered without sensor noise: the replay's PNG decoding of noisy VGA images (about 7 ms per
    frame set of two on this machine) would alone exceed the 4.2 ms a 240 fps frame allows; a live
    camera hands over raw pixels. The pipeline's work is the same."""
    actor = irmocap.SyntheticActor()
    poses = [actor.pose("walking", f / FPS) for f in range(frames)]
    options = irmocap.SyntheticOptions()
    options.read_noise_sigma = 0.0
    options.shot_noise_gain = 0.0
    irmocap.render_session(folder / "rec", simulate.thesis_rig(2), np.stack([p["markers_mm"] for p in poses]), FPS,
                           options=options, marker_names=poses[0]["labels"])
    irmocap.save_models(folder / "models.toml", actor.models())
    actor.config().save(folder / "actor.mocap")
    return folder


def one_run(folder: Path, with_ui: bool, browser) -> dict:
    spec = SessionSpec(source=folder / "rec", models=folder / "models.toml", mocap=folder / "actor.mocap",
                       paced=True, speed=1.0, loop=False)
    runner = SessionRunner(spec)
    times_ms: list[float] = []
    runner.session.on_frame(lambda fc: times_ms.append(fc.pipeline_ms))  # the same in both runs
    page = studio = None
    received = 0
    try:
        if with_ui:
            studio = BackgroundStudio(StudioServer(runner, max_hz=30.0), port=0).start()
            page = browser.new_page(viewport={"width": 1400, "height": 900})
            page.goto(studio.url)
            page.wait_for_function("window.studio && window.studio.hello !== null", timeout=30000)
        started = time.perf_counter()
        runner.start()
        while not runner.session.finished:
            time.sleep(0.02)
        wall_s = time.perf_counter() - started
        stats = runner.session.stats
        if page is not None:
            received = page.evaluate("window.studio.framesReceived")
    finally:
        if page is not None:
            page.close()
        if studio is not None:
            studio.close()
        runner.close()
    t = np.asarray(times_ms)
    return {
        "with_ui": with_ui,
        "frames": stats["frames_processed"],
        "timed": len(t),
        "median_ms": float(np.median(t)),
        "p90_ms": float(np.percentile(t, 90)),
        "fps": stats["frames_processed"] / wall_s,
        "source_dropped": stats["source_dropped"],
        "callback_dropped": stats["callback_dropped"],
        "browser_frames": received,
        "wall_s": wall_s,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=1200, help="frames of the 240 fps take (default 5 s)")
    parser.add_argument("--repeats", type=int, default=2, help="A/B pairs")
    parser.add_argument("--workdir", type=Path, help="keep the rendered take here (default: a temporary folder)")
    parser.add_argument("--quick", action="store_true", help="480 frames, one pair")
    args = parser.parse_args()
    if args.quick:
        args.frames, args.repeats = 480, 1
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        raise SystemExit("playwright is not installed: pip install -r requirements-dev.txt")
    if not Path(CHROMIUM).exists():
        raise SystemExit("chromium is not installed: apt-get install chromium")
    with tempfile.TemporaryDirectory(prefix="irmocap_ui_bench_") as tmp:
        folder = args.workdir or Path(tmp)
        if not (folder / "rec" / "session.toml").exists():
            render_take(folder, args.frames)
        runs = []
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=LAUNCH_ARGS)
            one_run(folder, False, browser)  # warm-up: file cache, imports
            for _ in range(args.repeats):
                runs.append(one_run(folder, False, browser))
                runs.append(one_run(folder, True, browser))
            browser.close()
    report(runs, args.frames)


def report(runs: list[dict], frames: int) -> None:
    print(f"2 VGA cameras (rendered without sensor noise), synthetic actor walking, {frames} frames replayed paced "
          f"at {FPS:.0f} frames/s, "
          "detect + reconstruct + models + MoCap module; UI: server sampling at 30 Hz, one headless Chromium "
          "drawing the camera views and the 3D scene.\n")
    print("| run | frames | timed | pipeline ms: median | p90 | frames/s | source dropped | frames in the browser |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for i, r in enumerate(runs):
        name = ("B: UI open" if r["with_ui"] else "A: no UI") + f" (#{i // 2 + 1})"
        print(f"| {name} | {r['frames']} | {r['timed']} | {r['median_ms']:.3f} | {r['p90_ms']:.3f} | {r['fps']:.1f} | "
              f"{r['source_dropped']} | {r['browser_frames'] if r['with_ui'] else '-'} |")
    a = [r for r in runs if not r["with_ui"]]
    b = [r for r in runs if r["with_ui"]]
    med_a = statistics.median(r["median_ms"] for r in a)
    med_b = statistics.median(r["median_ms"] for r in b)
    p90_a = statistics.median(r["p90_ms"] for r in a)
    p90_b = statistics.median(r["p90_ms"] for r in b)
    fps_a = statistics.median(r["fps"] for r in a)
    fps_b = statistics.median(r["fps"] for r in b)
    change = 100.0 * (med_b - med_a) / med_a
    print()
    print("| | no UI | UI open | change |")
    print("|---|---:|---:|---:|")
    print(f"| pipeline ms, median | {med_a:.3f} | {med_b:.3f} | {change:+.1f} % |")
    print(f"| pipeline ms, p90 | {p90_a:.3f} | {p90_b:.3f} | {100.0 * (p90_b - p90_a) / p90_a:+.1f} % |")
    print(f"| frames/s | {fps_a:.1f} | {fps_b:.1f} | {100.0 * (fps_b - fps_a) / fps_a:+.1f} % |")
    verdict = "met" if abs(change) <= 5.0 and fps_b >= 0.98 * fps_a else "NOT met"
    print(f"\nTarget: median pipeline time with the UI within 5 % of without, and the 240 fps rate kept: {verdict}.")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
