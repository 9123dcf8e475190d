"""Demo: replay a built-in sample session end to end and print per-frame 3D markers and timings.

    python -m irmocap.demo [--cameras 2] [--every 10] [--session DIR]

The sample session is rendered by the simulator from a real Vicon walking trial (BTKData,
see irmocap/data/README.md) as seen by the thesis' two VGA cameras, then replayed through the
pipeline (detect -> reconstruct) exactly as a recorded session would be.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from . import _core, simulate


def _match_errors(confirmed: np.ndarray, truth: np.ndarray, max_mm: float = 5.0) -> np.ndarray:
    """Distance of each confirmed 3D marker to the nearest true marker (those within max_mm)."""
    valid = truth[np.all(np.isfinite(truth), axis=1)]
    if confirmed.size == 0 or valid.size == 0:
        return np.empty(0)
    d = np.linalg.norm(confirmed[:, None, :] - valid[None, :, :], axis=2).min(axis=1)
    return d[d <= max_mm]


def run(cameras: int, every: int, session: Path | None, out=sys.stdout) -> int:
    if session is None:
        with tempfile.TemporaryDirectory(prefix="irmocap-demo-") as work:
            return _run(cameras, every, Path(work) / f"walk_{cameras}cam", out)
    return _run(cameras, every, session, out)


def _run(cameras: int, every: int, folder: Path, out) -> int:
    if not (folder / "session.toml").exists():
        print(f"rendering the sample session (real walking trial, {cameras} VGA cameras) into {folder} ...", file=out)
        t0 = time.perf_counter()
        simulate.render_walking_session(folder, num_cameras=cameras)
        print(f"  rendered in {time.perf_counter() - t0:.1f} s", file=out)
    truth = simulate.load_truth(folder) if (folder / "truth").exists() else None

    print(f"replaying {folder}", file=out)
    header = f"{'frame':>5} {'t_ms':>7} {'2D/cam':>9} {'3D ok':>5} {'ghost?':>6} {'err_mm':>7} {'detect_ms':>9} {'recon_ms':>8}"
    print(header, file=out)
    errors: list[np.ndarray] = []
    pipeline_ms: list[float] = []
    frames = 0
    t_start = time.perf_counter()
    # The sample sessions' capture volume: candidates outside it are ghosts geometry rules out.
    with _core.Session(source=f"replay:{folder}", reconstructor=simulate.walking_volume_options()) as s:
        for fc in s:
            frames += 1
            rec = fc.reconstruction
            confirmed = rec["positions"][rec["status"] == _core.MARKER_CONFIRMED]
            ambiguous = int(np.sum(rec["status"] == _core.MARKER_AMBIGUOUS))
            err = _match_errors(confirmed, truth.positions_mm[fc.index]) if truth is not None else np.empty(0)
            errors.append(err)
            pipeline_ms.append(fc.pipeline_ms)
            if fc.index % every == 0:
                counts = "/".join(str(len(m)) for m in fc.markers2d)
                t = fc.timings_ms
                rms = f"{np.sqrt(np.mean(err**2)):.3f}" if err.size else "-"
                print(
                    f"{fc.index:5d} {fc.timestamps_ns[0] / 1e6:7.1f} {counts:>9} {len(confirmed):5d} {ambiguous:6d} "
                    f"{rms:>7} {t.get('detect', 0):9.3f} {t.get('reconstruct', 0):8.3f}",
                    file=out,
                )
        stats = s.stats
    wall = time.perf_counter() - t_start
    all_err = np.concatenate(errors) if errors else np.empty(0)
    print("", file=out)
    print("summary", file=out)
    print(f"  frames replayed          {frames}", file=out)
    print(f"  replay rate              {frames / wall:.0f} frames/s (PNG decoding included)", file=out)
    print(f"  pipeline per frame       median {np.median(pipeline_ms):.3f} ms, max {np.max(pipeline_ms):.3f} ms", file=out)
    if all_err.size:
        print(f"  3D error vs truth        RMS {np.sqrt(np.mean(all_err**2)):.3f} mm over {all_err.size} markers", file=out)
    print(f"  dropped frames           {stats['source_dropped']}", file=out)
    return 0 if frames > 0 else 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m irmocap.demo", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cameras", type=int, default=2, help="number of simulated cameras (default 2, the thesis)")
    parser.add_argument("--every", type=int, default=10, help="print every N-th frame (default 10)")
    parser.add_argument("--session", type=Path, default=None,
                        help="replay this session folder instead (rendered there first if it does not exist)")
    args = parser.parse_args(argv)
    if args.cameras < 2:
        parser.error("--cameras must be at least 2 (3D needs two views)")
    if args.every < 1:
        parser.error("--every must be at least 1")
    try:
        return run(args.cameras, args.every, args.session)
    except (ValueError, OSError) as e:
        print(f"irmocap demo: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
