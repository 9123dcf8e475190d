#!/usr/bin/env python3
"""Labelling on motions the code was not tuned on (issue 14): every trial of the acceptance measure
(../shared/eval/check_labelling.py) turned into takes that are not in ../shared/data: the subject
mirrored left for right (coordinates and labels), the take played backwards, and the whole take
(static included) turned 90 degrees about the vertical and moved 1.5 m. Each is taught from its own
(equally transformed) static and scored with the measure's protocol (labelling.score): clean, and
10 % hidden + 5 ghosts over 3 seeds (the minimum, and the jumps summed). Further variants stand for
other subjects and labs: the subject 1.3 and 0.75 times as large (static and take scaled about the
static's centroid: an adult from a child, a small child), the take at half its rate (120 Hz for the
240 Hz hockey trials, 50 Hz for the 100 Hz walks), and a noisier lab (1 mm more noise on every marker
of the static and the take, fixed seed). `gaps` stands for occlusion as cameras see it, in runs rather
than frame by frame: every marker of the take hidden in runs of 0.05-0.45 s at random places (fixed
seed) until the runs add up to 10 % of the take (overlapping, so about 14 % of the marker frames are
hidden); the static is whole.

  python3 bench/label_variants.py [--data ../shared/data/real] [--seeds 3] [--variants mirrored,half-rate,...]
"""
import argparse
import pathlib
import sys

import numpy as np

REPO = pathlib.Path(__file__).resolve().parent.parent


VARIANTS = ("mirrored", "reversed", "turned", "scaled-1.3", "scaled-0.75", "half-rate", "noisier", "gaps")


def mirrored_labels(labels):
    """LASI <-> RASI and so on; a one-sided marker without a partner (Plug-in-Gait's RBAK) keeps its name."""
    names = set(labels)
    out = []
    for label in labels:
        other = {"L": "R", "R": "L"}.get(label[:1], "") + label[1:]
        out.append(other if len(label) > 1 and other in names else label)
    return out


def vertical_axis(static, labels):
    """The axis (0, 1 or 2) along which the head is farthest above the feet."""
    head = [i for i, label in enumerate(labels) if label.endswith("FHD") or label.endswith("BHD")]
    feet = [i for i, label in enumerate(labels) if label.endswith("HEE") or label.endswith("TOE")]
    rise = np.nanmean(static[head], axis=0) - np.nanmean(static[feet], axis=0)
    return int(np.argmax(np.abs(rise)))


def hidden_in_runs(pts, rate_hz, rng, fraction=0.10, shortest_s=0.05, longest_s=0.45):
    """The take with each marker hidden (NaN) in runs of shortest_s..longest_s at random places, until
    the runs add up to `fraction` of the take's frames."""
    out = pts.copy()
    frames = len(pts)
    for marker in range(pts.shape[1]):
        covered = 0
        while covered < fraction * frames:
            length = int(rng.uniform(shortest_s, longest_s) * rate_hz) + 1
            start = int(rng.integers(0, max(1, frames - length)))
            out[start:start + length, marker] = np.nan
            covered += length
    return out


def transform(name, static_pts, static_labels, pts, labels, rate_hz=100.0):
    """(static points, static labels, trial points, trial labels) of the variant `name`."""
    up = vertical_axis(static_pts, static_labels)
    if name == "mirrored":
        across = (up + 1) % 3  # a horizontal axis
        flip = np.ones(3)
        flip[across] = -1.0
        return static_pts * flip, mirrored_labels(static_labels), pts * flip, mirrored_labels(labels)
    if name.startswith("scaled-"):
        k = float(name.split("-", 1)[1])
        centre = np.nanmean(static_pts, axis=0)
        return (static_pts - centre) * k + centre, static_labels, (pts - centre) * k + centre, labels
    if name == "half-rate":
        return static_pts, static_labels, pts[::2].copy(), labels
    if name == "noisier":
        noise = np.random.default_rng(123)
        return (static_pts + noise.normal(0.0, 1.0, static_pts.shape), static_labels,
                pts + noise.normal(0.0, 1.0, pts.shape), labels)
    if name == "gaps":
        return static_pts, static_labels, hidden_in_runs(pts, rate_hz, np.random.default_rng(11)), labels
    if name == "reversed":
        return static_pts, static_labels, pts[::-1].copy(), labels
    if name == "turned":
        a, b = (up + 1) % 3, (up + 2) % 3
        turn = np.eye(3)
        turn[a, a], turn[a, b], turn[b, a], turn[b, b] = 0.0, -1.0, 1.0, 0.0
        shift = np.zeros(3)
        shift[a] = 1500.0
        return static_pts @ turn.T + shift, static_labels, pts @ turn.T + shift, labels
    raise ValueError(name)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default=str(REPO.parent / "shared/data/real"))
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--variants", default=",".join(VARIANTS), help="comma-separated, of: " + ", ".join(VARIANTS))
    args = parser.parse_args()
    sys.path.insert(0, str(REPO.parent / "shared/eval"))
    import check_labelling
    import labelling
    import mocapdata

    data = pathlib.Path(args.data)
    print("| trial | variant | clean | hide10 min | hide10 jumps |")
    print("|---|---|---:|---:|---:|")
    for trial, static_name in check_labelling.TRIALS.items():
        pts, labels, rate_hz = mocapdata.load(str(data / trial))
        if static_name:
            static_pts, static_labels, _ = mocapdata.load(str(data / static_name))
        else:
            static_pts, static_labels = pts, labels
        for variant in args.variants.split(","):
            # The static frame is chosen before the transform (turning the take backwards must not
            # move a trial's standing first frame to its end).
            static = check_labelling.static_frame(static_pts, first=static_name is None)
            s_pts, s_labels, t_pts, t_labels = transform(variant, static, static_labels, pts, labels, rate_hz)
            # The scorer reads the trial's labels in the static's order.
            order = [t_labels.index(label) for label in s_labels if label in t_labels]
            t_pts, t_labels = t_pts[:, order], [t_labels[i] for i in order]
            keep = [i for i, label in enumerate(s_labels) if label in t_labels]
            s_pts, s_labels = s_pts[keep], [s_labels[i] for i in keep]
            fit_frame, _ = check_labelling.adapter(s_labels, s_pts)
            clean = labelling.score(t_pts, t_labels, fit_frame, np.random.default_rng(0))
            accs, jumps = [], 0
            for seed in range(args.seeds):
                fit_frame, _ = check_labelling.adapter(s_labels, s_pts)
                s = labelling.score(t_pts, t_labels, fit_frame, np.random.default_rng(seed), hide=0.10, ghosts=5)
                accs.append(s["limb_accuracy"])
                jumps += s["jumps"]
            print(f"| {trial} | {variant} | {clean['limb_accuracy']:.4f} | {min(accs):.4f} | {jumps} |", flush=True)


if __name__ == "__main__":
    main()
