#!/usr/bin/env python3
"""Marker sets on real data (issue 14): teach from each lab's labelled static with its marker set,
then label the subject's trial, labels stripped.

For every static of ../shared/data/real: `teach_from_labelled_static` with the marker set the
labels choose (Plug-in-Gait LPSI/RPSI or SACR, the CMU-style 41 set); every frame of the trial
(its physical markers only: those the set knows) is shuffled and given 0.3 mm noise, then fitted
in order by one SkeletonFitter. A limb joint (elbow, wrist, knee, ankle, metatarsal) counts where
its marker was seen and is right within 2 mm of it (a wrist band: either marker or their centre).
Prints a markdown table: limb accuracy per trial and per joint, and the fit's time per frame.

  python3 bench/label_marker_sets.py [--data ../shared/data/real] [--repeat N]
"""
import argparse
import pathlib
import time

import numpy as np

import irmocap
from irmocap.labelled_trial import read_labelled_trial, static_frame

REPO = pathlib.Path(__file__).resolve().parent.parent
# static, trial, marker set (name or family)
PAIRS = [
    ("PiG_Calibration-FlatFoot-One.c3d", "PiG_Motion-FlatFoot-One.c3d", "plug-in-gait"),
    ("PiG_Calibration-FlatFoot-Hole.c3d", "PiG_Motion-FlatFoot-Hole.c3d", "plug-in-gait"),
    ("HC033A01.c3d", "HC033A10.c3d", "plug-in-gait"),
    ("HC033A01.c3d", "HC033A22.c3d", "plug-in-gait"),
    ("HC038A01.c3d", "HC038A11.c3d", "plug-in-gait"),
    ("HC038A01.c3d", "HC038A27.c3d", "plug-in-gait"),
    ("HC039A01.c3d", "HC039A17.c3d", "plug-in-gait"),
    ("HC040A04.c3d", "HC040A40.c3d", "plug-in-gait"),
    ("T.trc", "T.trc", "cmu-41"),
    ("T.trc", "ballet_reduced.trc", "cmu-41"),
]
LIMBS = ["l_elbow", "r_elbow", "l_wrist", "r_wrist", "l_knee", "r_knee", "l_ankle", "r_ankle",
         "l_metatarsal", "r_metatarsal"]


def label_trial(data, static_name, trial_name, set_name, seed=0):
    static = read_labelled_trial(data / static_name)
    marker_set = irmocap.MarkerSet.choose(set_name, static.labels)
    frame = static_frame(static, marker_set.required_labels())
    taught = irmocap.teach_from_labelled_static(marker_set, static.labels, static.positions_mm[frame])
    fitter = irmocap.SkeletonFitter(taught["models"], taught["config"])
    trial = read_labelled_trial(data / trial_name)
    columns = [i for i, label in enumerate(trial.labels) if label in marker_set.markers]
    labels = [trial.labels[i] for i in columns]
    rng = np.random.default_rng(seed)
    right = {j: 0 for j in LIMBS}
    asked = {j: 0 for j in LIMBS}
    times = []
    for points in trial.positions_mm[:, columns]:
        seen = np.isfinite(points[:, 0])
        cloud = points[seen] + rng.normal(0.0, 0.3, (int(seen.sum()), 3))
        cloud = cloud[rng.permutation(len(cloud))]
        t0 = time.perf_counter()
        fit = fitter.fit(cloud)
        times.append(time.perf_counter() - t0)
        for joint in LIMBS:
            truth = [points[labels.index(m)] for m in marker_set.joints[joint]
                     if m in labels and np.isfinite(points[labels.index(m), 0])]
            if not truth:
                continue
            if len(truth) == 2:
                truth.append(0.5 * (truth[0] + truth[1]))
            asked[joint] += 1
            q = fit.skeleton[joint]
            right[joint] += q is not None and min(np.linalg.norm(np.asarray(q) - t) for t in truth) <= 2.0
    return marker_set.name, right, asked, np.asarray(times) * 1e6, len(trial.positions_mm)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default=str(REPO.parent / "shared/data/real"))
    parser.add_argument("--repeat", type=int, default=1,
                        help="label each trial N times and time each frame by its fastest run (a shared "
                             "machine's other work only ever adds time; the labelling is the same each run)")
    args = parser.parse_args()
    if args.repeat < 1:
        parser.error("--repeat must be at least 1")
    data = pathlib.Path(args.data)
    print("| static -> trial | marker set | frames | limb accuracy | " + " | ".join(LIMBS) +
          " | fit median / p99 us |")
    print("|---|---|---:|---:|" + "---:|" * len(LIMBS) + "---:|")
    for static_name, trial_name, set_name in PAIRS:
        name, right, asked, us, frames = label_trial(data, static_name, trial_name, set_name)
        for _ in range(args.repeat - 1):
            us = np.minimum(us, label_trial(data, static_name, trial_name, set_name)[3])
        total = sum(right.values()) / max(sum(asked.values()), 1)
        per = " | ".join(f"{right[j] / asked[j]:.3f}" if asked[j] else "-" for j in LIMBS)
        print(f"| {static_name} -> {trial_name} | {name} | {frames} | {total:.3f} | {per} | "
              f"{np.median(us):.0f} / {np.percentile(us, 99):.0f} |")


if __name__ == "__main__":
    main()
