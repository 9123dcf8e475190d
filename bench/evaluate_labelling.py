#!/usr/bin/env python3
"""Labelling on real data (issue 3): the BTKData Plug-in-Gait walking trial, labels stripped.

Models and distances are taught from the static trial (PiG_Calibration-FlatFoot-One.c3d); every
frame of PiG_Motion-FlatFoot-One.c3d is shuffled, given 0.3 mm noise and, in the harder rows,
10 % (20 %) of its markers hidden at random and 5 (10) ghost points. Prints markdown tables:
labelling accuracy per condition (several seeds), model recognition, joint jumps, joint error to
the true marker and to Plug-in-Gait's own joint centres, and the fitter's time per frame.

  python3 bench/evaluate_labelling.py [--data ../shared/data/real] [--seeds 5]
Needs the installed irmocap package and ezc3d (requirements-dev.txt).
"""
import argparse
import pathlib
import sys
import time

import numpy as np

REPO = pathlib.Path(__file__).resolve().parent.parent


def read_c3d(path):
    import ezc3d

    from irmocap import plug_in_gait

    c3d = ezc3d.c3d(str(path))
    labels = [label.strip() for label in c3d["parameters"]["POINT"]["LABELS"]["value"]]
    data = np.transpose(c3d["data"]["points"][:3], (2, 1, 0)).astype(float)
    residuals = c3d["data"]["meta_points"]["residuals"][0].T
    data[(residuals < 0) | np.all(data == 0.0, axis=2)] = np.nan
    rows = [labels.index(m) for m in plug_in_gait.MARKERS]
    return data[:, rows], {label: data[:, i] for i, label in enumerate(labels)}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default=str(REPO.parent / "shared/data/real"))
    parser.add_argument("--seeds", type=int, default=5)
    args = parser.parse_args()
    import irmocap
    from irmocap import evaluation, plug_in_gait

    data = pathlib.Path(args.data)
    static, _ = read_c3d(data / "PiG_Calibration-FlatFoot-One.c3d")
    walk, everything = read_c3d(data / "PiG_Motion-FlatFoot-One.c3d")
    labels = list(plug_in_gait.MARKERS)
    models, config = plug_in_gait.teach_from_static(labels, static[0], actor="ANTO_M")
    centres = {j: everything[l] for j, l in plug_in_gait.JOINT_CENTRES.items() if l in everything}
    conditions = [("clean (shuffled, 0.3 mm noise)", 0.0, 0), ("10 % hidden + 5 ghosts", 0.10, 5),
                  ("20 % hidden + 10 ghosts", 0.20, 10)]
    print(f"Trial: {walk.shape[0]} frames at 100 Hz, {walk.shape[1]} markers; models taught from the static trial "
          f"({', '.join(m.name for m in models)}); seeds 1..{args.seeds}.\n")
    print("| condition | limb joints right (min / mean over seeds) | head / chest / pelvis found | jumps > 50 mm | "
          "fitted frames | target (issue 3) |")
    print("|---|---:|---:|---:|---:|---|")
    reports = {}
    for name, hide, ghosts in conditions:
        rs = []
        for seed in range(1, args.seeds + 1):
            frames, source = evaluation.corrupt_trial(walk, np.random.default_rng(seed), 0.3, hide, ghosts)
            fitter = irmocap.SkeletonFitter(models, config)
            rs.append(evaluation.evaluate_labelling(fitter, frames, source, labels, walk, plug_in_gait.LIMB_TRUTH,
                                                    joint_centres_mm=centres))
        reports[name] = rs
        right = [r.right_fraction for r in rs]
        found = [np.mean([r.models_found[m] for r in rs]) for m in ("head", "chest", "pelvis")]
        target = {0.0: ">= 99.5 % right, models >= 99.5 %", 0.10: ">= 97 % right, no jumps"}.get(hide, "—")
        print(f"| {name} | {100 * min(right):.2f} / {100 * np.mean(right):.2f} % | "
              f"{' / '.join(f'{100 * f:.1f}' for f in found)} % | {sum(len(r.jumps) for r in rs)} | "
              f"{100 * np.mean([r.fitted_fraction for r in rs]):.1f} % | {target} |")
    clean = reports[conditions[0][0]][0]
    print("\nPer joint, clean condition (seed 1): labelling, median distance of the joint to its true marker, and to "
          "Plug-in-Gait's joint centre (`*O` model outputs; the thesis takes marker positions as joints, SYSTEM.md §4, "
          "so this is the offset a joint-centre model would remove).\n")
    print("| joint | right | to true marker (mm) | to PiG joint centre (mm) |")
    print("|---|---:|---:|---:|")
    for joint, right in clean.right_by_joint.items():
        marker = clean.error_to_marker_mm.get(joint)
        centre = clean.error_to_centre_mm.get(joint)
        print(f"| {joint} | {100 * right:.1f} % | {marker:.2f} | " + (f"{centre:.0f} |" if centre else "— |"))
    # Time: the whole trial through fit_trial (recognition + fit, GIL released), per frame.
    frames, _ = evaluation.corrupt_trial(walk, np.random.default_rng(1), 0.3, 0.10, 5)
    fitter = irmocap.SkeletonFitter(models, config)
    best = float("inf")
    for _ in range(5):
        fitter.reset()
        t0 = time.perf_counter()
        fitter.fit_trial(frames)
        best = min(best, time.perf_counter() - t0)
    print(f"\n`SkeletonFitter.fit_trial` (recognition + fit, from Python) on the 10 %-hidden trial: "
          f"{1e6 * best / frames.shape[0]:.1f} us per frame (best of 5 runs over {frames.shape[0]} frames).")
    return 0


if __name__ == "__main__":
    sys.exit(main())
