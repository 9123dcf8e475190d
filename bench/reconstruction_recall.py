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

With --variants each trial is also turned into takes nobody tuned on (issue 15: "the same must hold
on trials the team does not have"): the subject 1.3 and 0.75 times as large (scaled about the
middle of its path on the floor; the reconstruction's volume scaled with it), markers of 10 and
19 mm instead of 14, the take played twice as fast (every second frame at the same rate: twice the
motion per frame and twice the motion blur), and the cameras placed differently: 5 m instead of
3.5 m in front of the target (markers fewer pixels), 2.3 m instead of 1.3 m high (looking down),
and aimed 0.6 m to the side of and 0.3 m below the walk's middle. OTHER_TRIALS are the walks (and
shots) of ../shared/data/real the default run does not render.

    .venv/bin/python bench/reconstruction_recall.py [--cameras 2 4] [--trials NAME ...] [--effects]
        [--occlusion-blur] [--reflections] [--no-predict] [--variants as-is,scaled-1.3,...]
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

import irmocap
from irmocap import reconstruction_evaluation, simulate

REAL = Path(__file__).resolve().parents[2] / "shared" / "data" / "real"
WALKS = ("PiG_Motion-FlatFoot-One", "PiG_Motion-FlatFoot-Hole", "HC033A10", "HC038A11", "HC039A17")
#: The trials of ../shared/data/real that WALKS leaves out: walks with a 90-degree turn, two hockey shots.
OTHER_TRIALS = ("HC033A22", "HC038A27", "HC040A40", "hockey_ti003", "hockey_wrist_shot_009")
VARIANTS = ("as-is", "scaled-1.3", "scaled-0.75", "markers-10mm", "markers-19mm", "double-speed", "cameras-far",
            "cameras-high", "cameras-aside")


def varied_trial(variant: str, trial: simulate.WalkingTrial) -> tuple[simulate.WalkingTrial, float]:
    """The trial of `variant` and the factor its size was scaled by."""
    positions = np.asarray(trial.positions_mm, dtype=np.float64)
    if variant.startswith("scaled-"):
        k = float(variant.split("-", 1)[1])
        # About the middle of the path (X = Y = 0 after labelled_walk), on the floor (the lowest marker).
        centre = np.array([0.0, 0.0, float(np.nanmin(positions[..., 2]))])
        positions = (positions - centre) * k + centre
        return simulate.WalkingTrial(positions.astype(np.float32), trial.labels, trial.rate_hz, trial.source), k
    if variant == "double-speed":
        return simulate.WalkingTrial(trial.positions_mm[::2].copy(), trial.labels, trial.rate_hz, trial.source), 1.0
    return trial, 1.0


def rig_of(variant: str, cameras: int, scene: simulate.Scene) -> irmocap.Rig:
    target = np.array(simulate.walking_target_mm(scene))
    placement = {}
    if variant == "cameras-far":
        placement["distance_mm"] = 5000.0
    elif variant == "cameras-high":
        placement["height_mm"] = 2300.0
    elif variant == "cameras-aside":
        target += (0.0, 600.0, -300.0)
    return simulate.thesis_rig(cameras, target_mm=tuple(target), **placement)


def volume_of(scale: float, floor_mm: float) -> irmocap.ReconstructorOptions:
    """The walking sessions' volume, scaled with the subject (about the middle of the floor)."""
    if scale == 1.0:
        return simulate.walking_volume_options()
    centre = np.array([0.0, 0.0, floor_mm])
    low = (np.array(simulate.WALKING_VOLUME_MIN_MM) - centre) * scale + centre
    high = (np.array(simulate.WALKING_VOLUME_MAX_MM) - centre) * scale + centre
    return irmocap.ReconstructorOptions(use_volume=True, volume_min_mm=tuple(low), volume_max_mm=tuple(high))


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
    parser.add_argument("--variants", default="as-is",
                        help="comma-separated, of: " + ", ".join(VARIANTS) + "; 'all' for every one")
    args = parser.parse_args()
    variants = list(VARIANTS) if args.variants == "all" else args.variants.split(",")
    unknown = [v for v in variants if v not in VARIANTS]
    if unknown:
        parser.error(f"unknown variant {unknown[0]!r}; choose from {', '.join(VARIANTS)}")
    effects = dict(partial_occlusion=True, exposure_s=0.002, marker_peak=400.0, bloom_fraction=0.1, vignetting=0.3,
                   hot_pixels_per_camera=20) if args.effects else {}
    if args.occlusion_blur:
        effects.update(partial_occlusion=True, exposure_s=0.002)
    if args.reflections:
        effects.update(glints_per_camera=6, strobes_per_camera=2, hot_pixels_per_camera=10)
    session = {"predict": False} if args.no_predict else {}
    print("| trial | variant | cameras | reflections | frames | distinct wanted | distinct recall | separable recall | RMS mm (distinct) "
          "| ghosts / confirmed | split markers / wrong / confirmed wrong | split RMS px "
          "| recentred (cut discs) / wrong / confirmed wrong | merged pairs flagged | continued / wrong | s |")
    print("|---|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.trials:
            walk = simulate.labelled_walk(args.data / f"{name}.c3d")
            for variant in variants:
                trial, scale = varied_trial(variant, walk)
                diameter = {"markers-10mm": 10.0, "markers-19mm": 19.0}.get(variant, 14.0)
                options = irmocap.SyntheticOptions(drop_probability=0.02, seed=11, marker_diameter_mm=diameter,
                                                   **effects)
                volume = volume_of(scale, float(np.nanmin(trial.positions_mm[..., 2])))
                for cameras in args.cameras:
                    start = time.perf_counter()
                    tag = f"{name}_{variant}_{cameras}"
                    rig = rig_of(variant, cameras, simulate.walking_scene(trial))
                    folder = simulate.render_walking_session(
                        Path(tmp) / tag, rig=rig, options=options, trial=trial, max_frames=args.max_frames)
                    runs = [("-" if not args.reflections else "unmasked", {})]
                    if args.reflections:
                        empty = Path(tmp) / f"{tag}_empty"
                        irmocap.render_session(empty, rig, np.full((100, 1, 3), np.nan), 100.0, options)
                        irmocap.learn_session_mask(empty).rig.save(Path(tmp) / f"{tag}_masked.toml")
                        runs.append(("masked", {"rig": str(Path(tmp) / f"{tag}_masked.toml")}))
                    frames = len(simulate.load_truth(folder).positions_mm)
                    for label, kwargs in runs:
                        s = reconstruction_evaluation.score_session(folder, volume, **kwargs, **session)
                        print(f"| {name} | {variant} | {cameras} | {label} | {frames} | {s.distinct} | "
                              f"{s.distinct_recall:.4f} | {s.separable_recall:.4f} | {s.distinct_rms_mm:.3f} | "
                              f"{s.ghosts} / {s.ghosts_unflagged} | "
                              f"{s.split_markers} / {s.wrong_splits} / {s.confirmed_wrong_splits} | "
                              f"{s.split_rms_px:.3f} | "
                              f"{s.recentred_markers} / {s.wrong_recentred} / {s.confirmed_wrong_recentred} | "
                              f"{s.merged_flagged}/{s.merged_pairs} | {s.continued} / {s.continued_wrong} | "
                              f"{time.perf_counter() - start:.0f} |",
                              flush=True)
                    # (A whole table's sessions would fill gigabytes of a shared disk: each goes once scored.)
                    for done in (folder, Path(tmp) / f"{tag}_empty"):
                        shutil.rmtree(done, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
