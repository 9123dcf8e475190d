#!/usr/bin/env python3
"""Issue 7: the web UI keeps up with a 240 fps replay without slowing the pipeline.

The same replay (the synthetic actor walking in front of the thesis' two VGA cameras, detect +
reconstruct + models + MoCap module, paced at 240 frames/s) runs without and with the studio:
its server sampling frames at 30 Hz for one connected headless Chromium that draws the camera
views and the 3D scene. The runs alternate (A C B D, A C B D, ..., A) so that load from other
processes on a shared machine falls on all. Reported side by side: the pipeline time per frame
(FrameContext.pipeline_ms, median and p90) and per module, frames/s, frames the source dropped,
and what the client got. Target: the median pipeline time with the UI within 5 % of without,
each UI run compared with the no-UI runs on either side of it (the host's drift is larger than
the effect on a shared machine).

    python3 bench/ui_overhead.py [--frames 1200] [--repeats 8] [--modes none,socket,browser,browser10]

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


class SocketClient:
    """A WebSocket client without a browser: reads and parses every message the server sends (what
    the page does before drawing), on its own thread."""

    def __init__(self, studio) -> None:
        import asyncio
        import threading

        self.url = studio.api("ws").replace("http://", "ws://") + "?token=" + studio.server.token
        self.frames = 0
        self._loop = asyncio.new_event_loop()
        self._stop = None
        self._connected = threading.Event()
        self._thread = threading.Thread(target=lambda: self._loop.run_until_complete(self._run()), daemon=True)
        self._thread.start()
        if not self._connected.wait(30):
            raise RuntimeError("the WebSocket client did not connect")

    async def _run(self) -> None:
        import asyncio
        import json

        import aiohttp

        self._stop = asyncio.Event()
        async with aiohttp.ClientSession() as http, http.ws_connect(self.url, max_msg_size=1 << 22) as ws:
            self._connected.set()
            while not self._stop.is_set():
                try:
                    message = await asyncio.wait_for(ws.receive(), 0.2)
                except asyncio.TimeoutError:
                    continue
                if message.type != aiohttp.WSMsgType.TEXT:
                    break
                self.frames += json.loads(message.data).get("type") == "frame"

    def close(self) -> None:
        self._loop.call_soon_threadsafe(self._stop.set)
        self._thread.join(timeout=10)


MODES = {"none": "A: no UI", "socket": "C: UI server + WebSocket client", "browser": "B: UI server + browser",
         "browser10": "D: UI server + browser at 10 Hz (/?hz=10)"}


def one_run(folder: Path, mode: str, browser) -> dict:
    spec = SessionSpec(source=folder / "rec", models=folder / "models.toml", mocap=folder / "actor.mocap",
                       paced=True, speed=1.0, loop=False)
    runner = SessionRunner(spec)
    times_ms: list[float] = []
    module_ms: dict[str, list[float]] = {}

    def on_frame(fc) -> None:  # the same in every run
        times_ms.append(fc.pipeline_ms)
        for name, ms in fc.timings_ms.items():
            module_ms.setdefault(name, []).append(ms)

    runner.session.on_frame(on_frame)
    page = studio = client = None
    received = 0
    try:
        if mode != "none":
            studio = BackgroundStudio(StudioServer(runner, max_hz=30.0), port=0).start()
        if mode == "socket":
            client = SocketClient(studio)
        if mode.startswith("browser"):
            page = browser.new_page(viewport={"width": 1400, "height": 900})
            page.goto(studio.url + ("&hz=10" if mode == "browser10" else ""))
            page.wait_for_function("window.studio && window.studio.hello !== null", timeout=30000)
        started = time.perf_counter()
        runner.start()
        while not runner.session.finished:
            time.sleep(0.02)
        wall_s = time.perf_counter() - started
        stats = runner.session.stats
        if page is not None:
            received = page.evaluate("window.studio.framesReceived")
        if client is not None:
            received = client.frames
    finally:
        if client is not None:
            client.close()
        if page is not None:
            page.close()
        if studio is not None:
            studio.close()
        runner.close()
    t = np.asarray(times_ms)
    return {
        "mode": mode,
        "frames": stats["frames_processed"],
        "timed": len(t),
        "median_ms": float(np.median(t)),
        "module_median_ms": {name: float(np.median(v)) for name, v in module_ms.items()},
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
    parser.add_argument("--repeats", type=int, default=8, help="cycles of the runs (A B C D, A B C D, ...)")
    parser.add_argument("--workdir", type=Path, help="keep the rendered take here (default: a temporary folder)")
    parser.add_argument("--quick", action="store_true", help="480 frames, one pair")
    parser.add_argument("--modes", default=",".join(MODES),
                        help=f"which runs, in this order, comma-separated, 'none' first (default: {','.join(MODES)})")
    args = parser.parse_args()
    if args.quick:
        args.frames, args.repeats = 480, 1
    modes = args.modes.split(",")
    if modes[0] != "none" or any(m not in MODES for m in modes):  # each cycle opens with its no-UI run
        raise SystemExit(f"--modes: a comma-separated list of {', '.join(MODES)} starting with 'none', not {args.modes!r}")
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
            one_run(folder, "none", browser)  # warm-up: file cache, imports
            for _ in range(args.repeats):
                for mode in modes:
                    runs.append(one_run(folder, mode, browser))
            runs.append(one_run(folder, "none", browser))  # closes the last cycle's bracket
            browser.close()
    report(runs, args.frames, modes)


def report(runs: list[dict], frames: int, modes: list[str]) -> None:
    print(f"2 VGA cameras (rendered without sensor noise), synthetic actor walking, {frames} frames replayed paced "
          f"at {FPS:.0f} frames/s, detect + reconstruct + models + MoCap module. UI: the server sampling at 30 Hz "
          "for one client, either a plain WebSocket client that parses every message (C) or a headless Chromium "
          "that also draws both camera views and the 3D scene (B, software WebGL on the same two cores).\n")
    print("| run | frames | timed | pipeline ms: median | p90 | frames/s | source dropped | frames to the client |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for i, r in enumerate(runs):
        name = MODES[r["mode"]] + f" (#{i // len(modes) + 1})"
        print(f"| {name} | {r['frames']} | {r['timed']} | {r['median_ms']:.3f} | {r['p90_ms']:.3f} | {r['fps']:.1f} | "
              f"{r['source_dropped']} | {r['browser_frames'] if r['mode'] != 'none' else '-'} |")
    by_mode = {m: [r for r in runs if r["mode"] == m] for m in modes}
    pooled = {m: {k: statistics.median(r[k] for r in rs) for k in ("median_ms", "p90_ms", "fps")}
              for m, rs in by_mode.items()}
    base = pooled["none"]
    others = [m for m in modes if m != "none"]
    print()
    print("| medians over the runs | " + MODES["none"] + "".join(f" | {MODES[m]} | change" for m in others) + " |")
    print("|---|---:" + "|---:|---:" * len(others) + "|")
    for key, label, fmt in (("median_ms", "pipeline ms, median", "{:.3f}"), ("p90_ms", "pipeline ms, p90", "{:.3f}"),
                            ("fps", "frames/s", "{:.1f}")):
        cells = [fmt.format(base[key])]
        for m in others:
            cells += [fmt.format(pooled[m][key]), f"{100.0 * (pooled[m][key] - base[key]) / base[key]:+.1f} %"]
        print(f"| {label} | " + " | ".join(cells) + " |")
    # Where the time goes: each module's median per run, the median over the runs.
    module_names = list(runs[0]["module_median_ms"])
    print()
    print("| module: median ms over the runs | " + MODES["none"] + "".join(f" | {MODES[m]} | change" for m in others)
          + " |")
    print("|---|---:" + "|---:|---:" * len(others) + "|")
    for name in module_names:
        per_mode = {m: statistics.median(r["module_median_ms"][name] for r in by_mode[m]) for m in modes}
        cells = [f"{per_mode['none']:.4f}"]
        for m in others:
            change = 100.0 * (per_mode[m] - per_mode["none"]) / per_mode["none"] if per_mode["none"] > 0 else 0.0
            cells += [f"{per_mode[m]:.4f}", f"{change:+.1f} %"]
        print(f"| {name} | " + " | ".join(cells) + " |")
    # Paired: each UI run against the no-UI runs just before and after it (the mean of the two), so
    # that the host's slow drift, larger here than the effect, cancels; the median of those changes
    # with a bootstrap 90 % interval.
    paired = paired_changes(runs, modes)
    print()
    print("| paired change of the median pipeline time | runs | median | 90 % interval (bootstrap) |")
    print("|---|---:|---:|---|")
    for m in others:
        low, high = bootstrap_interval(paired[m])
        print(f"| {MODES[m]} | {len(paired[m])} | {statistics.median(paired[m]):+.1f} % | {low:+.1f} % to {high:+.1f} % |")
    print()
    for m in others:
        change = statistics.median(paired[m])
        kept = pooled[m]["fps"] >= 0.98 * base["fps"]
        verdict = "met" if change <= 5.0 and kept else "NOT met"
        print(f"{MODES[m]}: median pipeline time {change:+.1f} % (paired; target <= +5 %), "
              f"{'240 fps kept' if kept else 'frame rate NOT kept'}: {verdict}.")
    sys.stdout.flush()


def paired_changes(runs: list[dict], modes: list[str]) -> dict[str, list[float]]:
    """Per UI run, its median pipeline time's change (%) against the mean of the no-UI runs that
    bracket it (the next cycle's, or only the one before for the last cycle)."""
    cycle = len(modes)
    baselines = [r["median_ms"] for r in runs if r["mode"] == "none"]
    changes: dict[str, list[float]] = {m: [] for m in modes if m != "none"}
    for i, r in enumerate(runs):
        if r["mode"] == "none":
            continue
        k = i // cycle
        around = baselines[k:k + 2]
        base = sum(around) / len(around)
        changes[r["mode"]].append(100.0 * (r["median_ms"] - base) / base)
    return changes


def bootstrap_interval(values: list[float], level: float = 0.90, draws: int = 10000) -> tuple[float, float]:
    rng = np.random.default_rng(7)
    samples = rng.choice(np.asarray(values), size=(draws, len(values)), replace=True)
    medians = np.median(samples, axis=1)
    tail = 100.0 * (1.0 - level) / 2.0
    return float(np.percentile(medians, tail)), float(np.percentile(medians, 100.0 - tail))


if __name__ == "__main__":
    main()
