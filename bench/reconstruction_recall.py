"""Reconstruction recall on real walking trials rendered for the thesis' VGA cameras (issue 15).

Each trial of ../shared/data/real/ (Plug-in-Gait walks of two labs: an adult, four children) is
turned to walk along X through the thesis' volume and rendered with sensor noise and 2 % of the
markers dropped at random, for 2 and 4 cameras; the session is replayed (detect -> reconstruct)
and scored against the truth (irmocap.reconstruction_evaluation): of the markers whose centres
are >= 3 px from every other blob's centre in >= 2 cameras, the share reconstructed within 5 mm
("distinct"), the same for markers whose blobs are >= 3 px apart ("separable"), RMS, ghosts,
and the markers taken out of merged blobs: how many, how many wrong (> 1 px from every true
centre), confirmed 3D points using a wrong one, and the split centres' RMS error; the same counts
for the markers recentred as one cut disc.

With --reflections each camera also sees static reflections (glints, two other cameras' strobe
rings, hot pixels): every trial is scored without a mask and with the mask `irmocap mask` learns
from 1 s of the same rig's empty volume (irmocap.learn_session_mask).

    .venv/bin/python bench/reconstruction_recall.py [--cameras 2 4] [--trials NAME ...] [--effects]
        [--occlusion-blur] [--reflections] [--no-predict]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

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
    parser.add_argument("--occlusion-blur", action="store_true",
                        help="the issue's conditions: the body hides parts of discs and a 2 ms exposure blurs them "
                             "(with --reflections: and static reflections, masked)")
    parser.add_argument("--no-predict", action="store_true",
                        help="detect every frame on its own (Session(predict=False)), as before the prediction")
    parser.add_argument("--reflections", action="store_true",
                        help="static reflections in every camera (6 glints, 2 strobe rings, 10 hot pixels), scored "
                             "unmasked and with the mask learnt from the empty volume")
    args = parser.parse_args()
    effects = dict(partial_occlusion=True, exposure_s=0.002, marker_peak=400.0, bloom_fraction=0.1, vignetting=0.3,
                   hot_pixels_per_camera=20) if args.effects else {}
    if args.occlusion_blur:
        effects.update(partial_occlusion=True, exposure_s=0.002)
    if args.reflections:
        effects.update(glints_per_camera=6, strobes_per_camera=2, hot_pixels_per_camera=10)
    session = {"predict": False} if args.no_predict else {}
    options = irmocap.SyntheticOptions(drop_probability=0.02, seed=11, **effects)
    print("| trial | cameras | reflections | frames | distinct wanted | distinct recall | separable recall | RMS mm (distinct) "
          "| ghosts / confirmed | split markers / wrong / confirmed wrong | split RMS px "
          "| recentred (cut discs) / wrong / confirmed wrong | merged pairs flagged | continued / wrong | s |")
    print("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.trials:
            trial = simulate.labelled_walk(args.data / f"{name}.c3d")
            for cameras in args.cameras:
                start = time.perf_counter()
                rig = simulate.thesis_rig(cameras, target_mm=simulate.walking_target_mm(simulate.walking_scene(trial)))
                folder = simulate.render_walking_session(
                    Path(tmp) / f"{name}_{cameras}", rig=rig, options=options, trial=trial, max_frames=args.max_frames)
                runs = [("-" if not args.reflections else "unmasked", {})]
                if args.reflections:
                    empty = Path(tmp) / f"{name}_{cameras}_empty"
                    irmocap.render_session(empty, rig, np.full((100, 1, 3), np.nan), 100.0, options)
                    irmocap.learn_session_mask(empty).rig.save(Path(tmp) / f"{name}_{cameras}_masked.toml")
                    runs.append(("masked", {"rig": str(Path(tmp) / f"{name}_{cameras}_masked.toml")}))
                frames = len(simulate.load_truth(folder).positions_mm)
                for label, kwargs in runs:
                    s = reconstruction_evaluation.score_session(folder, simulate.walking_volume_options(), **kwargs,
                                                                **session)
                    print(f"| {name} | {cameras} | {label} | {frames} | {s.distinct} | {s.distinct_recall:.4f} | "
                          f"{s.separable_recall:.4f} | {s.distinct_rms_mm:.3f} | {s.ghosts} / {s.ghosts_unflagged} | "
                          f"{s.split_markers} / {s.wrong_splits} / {s.confirmed_wrong_splits} | {s.split_rms_px:.3f} | "
                          f"{s.recentred_markers} / {s.wrong_recentred} / {s.confirmed_wrong_recentred} | "
                          f"{s.merged_flagged}/{s.merged_pairs} | {s.continued} / {s.continued_wrong} | "
                          f"{time.perf_counter() - start:.0f} |",
                          flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
