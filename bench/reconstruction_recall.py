"""Reconstruction recall on real walking trials rendered for the thesis' VGA cameras (issue 15).

Each trial of ../shared/data/real/ (Plug-in-Gait walks of two labs: an adult, four children) is
turned to walk along X through the thesis' volume and rendered with sensor noise and 2 % of the
markers dropped at random, for 2 and 4 cameras; the session is replayed (detect -> reconstruct)
and scored against the truth (irmocap.reconstruction_evaluation): of the markers whose centres
are >= 3 px from every other blob's centre in >= 2 cameras, the share reconstructed within 5 mm
("distinct"), the same for markers whose blobs are >= 3 px apart ("separable"), RMS, ghosts,
and the markers taken out of merged blobs: how many, how many wrong (> 1 px from every true
centre), confirmed 3D points using a wrong one, and the split centres' RMS error.

    .venv/bin/python bench/reconstruction_recall.py [--cameras 2 4] [--trials NAME ...]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import irmocap
from irmocap import reconstruction_evaluation, simulate

REAL = Path(__file__).resolve().parents[2] / "shared" / "data" / "real"
WALKS = ("PiG_Motion-FlatFoot-One", "PiG_Motion-FlatFoot-Hole", "HC033A10", "HC038A11", "HC039A17")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cameras", type=int, nargs="+", default=[2, 4])
    parser.add_argument("--trials", nargs="+", default=list(WALKS))
    parser.add_argument("--data", type=Path, default=REAL)
    parser.add_argument("--max-frames", type=int, default=None)
    parser.add_argument("--effects", action="store_true",
                        help="real-image effects on: the body hides parts of discs, 2 ms exposure (motion blur), "
                             "saturation, bloom, vignetting, hot pixels")
    args = parser.parse_args()
    options = irmocap.SyntheticOptions(drop_probability=0.02, seed=11)
    if args.effects:
        options = irmocap.SyntheticOptions(
            drop_probability=0.02, seed=11, partial_occlusion=True, exposure_s=0.002, marker_peak=400.0,
            bloom_fraction=0.1, vignetting=0.3, hot_pixels_per_camera=20)
    print("| trial | cameras | frames | distinct wanted | distinct recall | separable recall | RMS mm (distinct) "
          "| ghosts / confirmed | split markers / wrong / confirmed wrong | split RMS px | merged pairs flagged | s |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.trials:
            trial = simulate.labelled_walk(args.data / f"{name}.c3d")
            for cameras in args.cameras:
                start = time.perf_counter()
                folder = simulate.render_walking_session(
                    Path(tmp) / f"{name}_{cameras}", num_cameras=cameras, options=options, trial=trial,
                    max_frames=args.max_frames)
                s = reconstruction_evaluation.score_session(folder, simulate.walking_volume_options())
                frames = len(simulate.load_truth(folder).positions_mm)
                print(f"| {name} | {cameras} | {frames} | {s.distinct} | {s.distinct_recall:.4f} | "
                      f"{s.separable_recall:.4f} | {s.distinct_rms_mm:.3f} | {s.ghosts} / {s.ghosts_unflagged} | "
                      f"{s.split_markers} / {s.wrong_splits} / {s.confirmed_wrong_splits} | {s.split_rms_px:.3f} | "
                      f"{s.merged_flagged}/{s.merged_pairs} | {time.perf_counter() - start:.0f} |",
                      flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
