#!/usr/bin/env python3
"""Where the fitter puts a wrist whose band marker is hidden (issue 14, "any motion").

The wrist of a two-marker band (Plug-in-Gait's WRA/WRB) is one of the band's markers, the same
one every frame. In a frame where that marker is hidden and its partner seen, the fitter predicts
it from the partner and the band's last state (`SkeletonFit.predicted` names the wrist). This
bench scores that prediction against the hidden marker's true place, over every trial the
acceptance measure lists (../shared/eval/check_labelling.py) and its protocol: each frame shuffled,
0.3 mm noise, 10 % of the markers hidden at random and 5 ghosts, fitted in order by one
`SkeletonFitter`. The acceptance measure itself cannot see this: it only judges a wrist where its
marker was seen.

Run it once per build (PYTHONPATH=<the package before> / <after>) and compare:

  PYTHONPATH=python python3 bench/wrist_band_prediction.py [--seeds 3] [--data ../shared/data/real]
"""
import argparse
import pathlib
import sys

import numpy as np

REPO = pathlib.Path(__file__).resolve().parent.parent


def predicted_wrist_errors(eval_dir: pathlib.Path, data: pathlib.Path, trial: str, seed: int) -> list[float]:
    sys.path.insert(0, str(eval_dir))
    import check_labelling
    import labelling
    import mocapdata

    import irmocap
    from irmocap import plug_in_gait

    points, labels, _ = mocapdata.load(str(data / trial))
    static_trial = check_labelling.TRIALS[trial]
    static_points, static_labels = mocapdata.load(str(data / static_trial))[:2] if static_trial else (points, labels)
    static = check_labelling.static_frame(static_points, first=static_trial is None)
    models, config = plug_in_gait.teach_from_static(static_labels, static)
    fitter = irmocap.SkeletonFitter(models, config)
    index = {label: i for i, label in enumerate(labels)}
    rng = np.random.default_rng(seed)
    errors = []
    for frame in points:
        cloud, kept = labelling.perturb(frame, rng, 0.3, 0.1, 5, return_kept=True)
        fit = fitter.fit(cloud)
        for side, joint in (("L", "l_wrist"), ("R", "r_wrist")):
            band = [index.get(side + "WRA"), index.get(side + "WRB")]
            if None in band or joint not in fit.predicted or fit.skeleton[joint] is None:
                continue
            seen = [m for m in band if m in kept and np.isfinite(frame[m][0])]
            hidden = [m for m in band if m not in kept and np.isfinite(frame[m][0])]
            if len(seen) != 1 or len(hidden) != 1:
                continue
            errors.append(float(np.linalg.norm(np.asarray(fit.skeleton[joint]) - frame[hidden[0]])))
    return errors


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=pathlib.Path, default=REPO.parent / "shared" / "data" / "real")
    parser.add_argument("--eval", type=pathlib.Path, default=REPO.parent / "shared" / "eval")
    parser.add_argument("--seeds", type=int, default=3)
    args = parser.parse_args()
    sys.path.insert(0, str(args.eval))
    import check_labelling

    print("| trial | predicted wrists | median mm | p90 mm | within 2 mm | within 5 mm |")
    print("|---|---:|---:|---:|---:|---:|")
    everything = []
    for trial in check_labelling.TRIALS:
        errors = [e for seed in range(args.seeds) for e in predicted_wrist_errors(args.eval, args.data, trial, seed)]
        everything += errors
        e = np.asarray(errors)
        print(f"| {trial} | {len(e)} | {np.median(e):.2f} | {np.percentile(e, 90):.2f} | {np.mean(e <= 2):.3f} | "
              f"{np.mean(e <= 5):.3f} |", flush=True)
    e = np.asarray(everything)
    print(f"| all | {len(e)} | {np.median(e):.2f} | {np.percentile(e, 90):.2f} | {np.mean(e <= 2):.3f} | "
          f"{np.mean(e <= 5):.3f} |")


if __name__ == "__main__":
    main()
