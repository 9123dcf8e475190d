"""The fit's cost as the cloud grows (issue 20, item 5), on real data.

Two scenes, built from real Plug-in-Gait walks in ../shared/data/real, each actor taught from its
own static (plug_in_gait.teach_from_static, as ../shared/eval/check_labelling.py does):

- "four actors": four trials of different subjects walking side by side in lanes `--lane-mm`
  apart, two props (rigid models of 4 markers, moving along a circle between the lanes, turning)
  and `--ghosts` uniformly random ghosts per frame in the volume (its box grown by 300 mm): about
  190 points. Timed: MultiActorFitter.fit (every actor); the props' ModelRecognizer separately.
- "one actor among N ghosts": one walk with N ghosts per frame in its box grown by 300 mm (as
  labelling.perturb draws them), N in `--ghost-counts`. Timed: SkeletonFitter.fit.

Every marker gets 0.3 mm noise (labelling.perturb), a `--hide` share is hidden, the cloud shuffled.
Scored: the fit's status (fitted share) and the limb accuracy (labelling.py's JOINT_TRUTH rule: a
limb joint within 2 mm of its true marker, where that marker was seen).

Side by side: every `--build` (name=PYTHONPATH) runs the same frames in its own process, the builds
taking turns for `--repeats` rounds; a frame's time is its fastest run (the fit is deterministic,
the slower runs are the machine's other work). Times are from Python around fit() (the C++ runs with
the GIL released; the array conversion and the result's copy are included).

    python bench/multi_actor_cost.py --build today=/tmp/h20flat_base/python --build new=python [--repeats 3]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
SHARED = HERE.parents[1] / "shared"
EVAL = SHARED / "eval"
REAL = SHARED / "data" / "real"
# (trial, its static trial), four different subjects
FOUR = (("PiG_Motion-FlatFoot-One.c3d", "PiG_Calibration-FlatFoot-One.c3d"), ("HC038A27.c3d", "HC038A01.c3d"),
        ("HC033A10.c3d", "HC033A01.c3d"), ("HC039A17.c3d", "HC039A01.c3d"))
# Two props: 4 markers each, no symmetry, different shapes (mm, in the prop's frame).
PROP_SHAPES = (np.array([[0.0, 0.0, 0.0], [180.0, 0.0, 0.0], [60.0, 110.0, 0.0], [20.0, 40.0, 90.0]]),
               np.array([[0.0, 0.0, 0.0], [0.0, 240.0, 0.0], [70.0, 30.0, 0.0], [-40.0, 150.0, 60.0]]))


def eval_modules():
    sys.path.insert(0, str(EVAL))
    try:
        import check_labelling
        import labelling
        import mocapdata
    finally:
        sys.path.remove(str(EVAL))
    return check_labelling, labelling, mocapdata


def load_subject(data, trial, static_trial):
    check_labelling, _, mocapdata = eval_modules()
    points, labels, _ = mocapdata.load(str(data / trial))
    static_points, static_labels, _ = mocapdata.load(str(data / static_trial))
    return {"name": trial.split(".")[0], "points": points, "labels": list(labels),
            "static_labels": list(static_labels), "static": check_labelling.static_frame(static_points)}


def _rot_z(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def four_actor_scene(data, lane_mm):
    """The four walks over their common length, each turned to walk along +X and moved into its
    lane (lane k at y = k * lane_mm), the walks' middles at x = 0."""
    subjects = [load_subject(data, t, s) for t, s in FOUR]
    frames = min(len(s["points"]) for s in subjects)
    for k, s in enumerate(subjects):
        P = s["points"][:frames]
        c = np.nanmean(P, axis=1)
        d = c[-1] - c[0]
        R = _rot_z(-np.arctan2(d[1], d[0]))
        P = P @ R.T
        mid = np.nanmean(P[frames // 2], axis=0)
        P = P + np.array([-mid[0], k * lane_mm - mid[1], 0.0])
        s["points"] = P
    return subjects, frames


def prop_poses(frames, centre, radius_mm, phase):
    """A prop's poses: around a horizontal circle at 1 m height, 1/3 turn per 100 frames, turning
    about its own axes as it goes (rotation, translation per frame)."""
    out = []
    for f in range(frames):
        a = phase + 2.0 * np.pi * f / 300.0
        t = np.array([centre[0] + radius_mm * np.cos(a), centre[1] + radius_mm * np.sin(a), 1000.0 + 150.0 * np.sin(2 * a)])
        R = _rot_z(a) @ np.array([[1, 0, 0], [0, np.cos(0.5 * a), -np.sin(0.5 * a)], [0, np.sin(0.5 * a), np.cos(0.5 * a)]])
        out.append((R, t))
    return out


def make_frames(args):
    """Everything both builds need, drawn once: per frame of each scene the shuffled cloud, who each
    row is (subject index, -1 ghost, -2 prop) and per subject its kept marker indices."""
    _, labelling, _ = eval_modules()
    rng = np.random.default_rng(args.seed)
    subjects, frames = four_actor_scene(args.data, args.lane_mm)
    if args.frames:
        frames = min(frames, args.frames)
    centre = np.array([0.0, 1.5 * args.lane_mm])
    props = [prop_poses(frames, centre + np.array([0.0, (k - 0.5) * args.lane_mm]), 600.0, k * np.pi) for k in range(2)]
    four = []
    for f in range(frames):
        parts, origin, kept_all = [], [], []
        for i, s in enumerate(subjects):
            P, kept = labelling.perturb(s["points"][f], rng, hide=args.hide, return_kept=True)
            parts.append(P)
            origin.append(np.full(len(P), i))
            kept_all.append(sorted(kept))
        for k, shape in enumerate(PROP_SHAPES):
            R, t = props[k][f]
            parts.append(shape @ R.T + t + rng.normal(0.0, 0.3, shape.shape))
            origin.append(np.full(len(shape), -2))
        cloud = np.vstack(parts)
        lo, hi = cloud.min(0) - 300.0, cloud.max(0) + 300.0
        parts.append(rng.uniform(lo, hi, (args.ghosts, 3)))
        origin.append(np.full(args.ghosts, -1))
        Q, o = np.vstack(parts), np.concatenate(origin)
        order = rng.permutation(len(Q))
        four.append({"points": Q[order].tolist(), "origin": o[order].tolist(), "kept": kept_all})
    single = {}
    s = subjects[0]
    for n in args.ghost_counts:
        seq = []
        r = np.random.default_rng(args.seed + 1000 + n)
        for f in range(frames):
            P, kept = labelling.perturb(s["points"][f], r, hide=args.hide, ghosts=n, return_kept=True)
            seq.append({"points": P.tolist(), "kept": sorted(kept)})
        single[str(n)] = seq
    props_taught = [{"name": f"prop{k}", "markers": (shape @ props[k][0][0].T + props[k][0][1]).tolist()}
                    for k, shape in enumerate(PROP_SHAPES)]
    return {"subjects": [{k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in s.items()} for s in subjects],
            "frames": frames, "four": four, "single": single, "props": props_taught}


# --- the worker: one build, one run over the frames ------------------------------------------------

def _fitted(fit):
    return int(getattr(fit, "fitted", False))


def worker(scene_file):
    import irmocap
    from irmocap import plug_in_gait

    _, labelling, _ = eval_modules()
    scene = json.loads(Path(scene_file).read_text())
    subjects = scene["subjects"]
    for s in subjects:
        s["points"] = np.asarray(s["points"], dtype=float)
        s["static"] = np.asarray(s["static"], dtype=float)
    taught = [plug_in_gait.teach_from_static(s["static_labels"], s["static"]) for s in subjects]
    out = {}

    def new_score():
        return {"right": 0, "asked": 0, "fitted": 0, "foreign": 0}

    # Four actors, two props, ghosts.
    fitter = irmocap.MultiActorFitter({s["name"]: taught[i] for i, s in enumerate(subjects)})
    props = irmocap.ModelRecognizer([irmocap.teach_model(p["name"], np.asarray(p["markers"])) for p in scene["props"]])
    times, prop_times, points_per_frame, props_found = [], [], [], 0
    scores = [new_score() for _ in subjects]
    for f, frame in enumerate(scene["four"]):
        Q = np.asarray(frame["points"])
        origin = np.asarray(frame["origin"])
        points_per_frame.append(len(Q))
        t0 = time.perf_counter()
        fits = fitter.fit(Q)
        times.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        found = props.recognize(Q)
        prop_times.append(time.perf_counter() - t0)
        props_found += sum(1 for m in found.values() if m.found)
        for i, s in enumerate(subjects):
            fit = fits[s["name"]]
            scores[i]["fitted"] += _fitted(fit)
            sc = scores[i]
            _score_limbs(labelling, s["labels"], s["points"][f], frame["kept"][i], fit, sc)
            taken = [p for p in fit.point_of_joint if p >= 0]
            sc["foreign"] += sum(1 for p in taken if origin[p] != i)
    out["four"] = {"times_s": times, "prop_times_s": prop_times, "points": points_per_frame, "scores": scores,
                   "props_found": props_found, "names": [s["name"] for s in subjects]}
    # One actor among N ghosts.
    out["single"] = {}
    s = subjects[0]
    for n, seq in scene["single"].items():
        fitter = irmocap.SkeletonFitter(*taught[0])
        times, sc = [], new_score()
        for f, frame in enumerate(seq):
            Q = np.asarray(frame["points"])
            t0 = time.perf_counter()
            fit = fitter.fit(Q)
            times.append(time.perf_counter() - t0)
            sc["fitted"] += _fitted(fit)
            _score_limbs(labelling, s["labels"], s["points"][f], frame["kept"], fit, sc)
        out["single"][n] = {"times_s": times, "score": sc, "points": len(seq[0]["points"])}
    print(json.dumps(out))


def _score_limbs(labelling, labels, true_points, kept, fit, score):
    L = {l: i for i, l in enumerate(labels)}
    kept = set(kept)
    sk = fit.skeleton
    for j, labs in labelling.JOINT_TRUTH.items():
        if j not in labelling.LIMB_JOINTS:
            continue
        T = [true_points[L[l]] for l in labs if l in L and L[l] in kept]
        if not T:
            continue
        if len(T) == 2:
            T.append(0.5 * (T[0] + T[1]))
        score["asked"] += 1
        q = sk[j]
        if q is not None and min(np.linalg.norm(np.asarray(q) - t) for t in T) <= 2.0:
            score["right"] += 1


# --- the driver ------------------------------------------------------------------------------------

def run_build(pythonpath, scene_file):
    env = dict(os.environ, PYTHONPATH=pythonpath)
    done = subprocess.run([sys.executable, __file__, "--worker", str(scene_file)], env=env, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"the run with PYTHONPATH={pythonpath} failed:\n{done.stderr[-3000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def us_stats(runs, key_path):
    def get(r):
        x = r
        for k in key_path:
            x = x[k]
        return x
    t = 1e6 * np.min([get(r) for r in runs], axis=0)
    return np.median(t), np.percentile(t, 99), t.max()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=REAL)
    ap.add_argument("--build", action="append", default=[], metavar="NAME=PYTHONPATH",
                    help="a build to time (repeat to compare; default: the irmocap importable now)")
    ap.add_argument("--ghosts", type=int, default=30, help="ghosts per frame in the four-actor scene")
    ap.add_argument("--ghost-counts", type=lambda s: [int(x) for x in s.split(",")], default=[0, 20, 50, 100, 150])
    ap.add_argument("--lane-mm", type=float, default=1500.0)
    ap.add_argument("--hide", type=float, default=0.0, help="share of markers hidden per frame")
    ap.add_argument("--frames", type=int, default=0, help="at most this many frames (0: the walks' common length)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.worker:
        worker(a.worker)
        return
    builds = [b.split("=", 1) for b in a.build] or [["current", os.environ.get("PYTHONPATH", "")]]
    scene = make_frames(a)
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        scene_file = Path(tmp) / "scene.json"
        scene_file.write_text(json.dumps(scene))
        runs = {name: [] for name, _ in builds}
        for _ in range(a.repeats):
            for name, path in builds:
                runs[name].append(run_build(path, scene_file))
    first = runs[builds[0][0]][0]
    print(f"{scene['frames']} frames; four actors ({', '.join(first['four']['names'])}), lanes {a.lane_mm:.0f} mm apart, "
          f"2 props, {a.ghosts} ghosts: {np.mean(first['four']['points']):.0f} points per frame on average; "
          f"hidden {a.hide:.0%}; fastest of {a.repeats} runs per frame")
    print()
    print("| scene | build | fit median / p99 / max (us) | fitted frames | limb accuracy | joints from another's markers or a ghost |")
    print("|---|---|---|---|---|---|")
    for name, _ in builds:
        r = runs[name][0]["four"]
        med, p99, mx = us_stats([x["four"] for x in runs[name]], ["times_s"])
        fitted = " / ".join(f"{s['fitted'] / len(r['times_s']):.1%}" for s in r["scores"])
        acc = " / ".join(f"{s['right'] / max(s['asked'], 1):.4f}" for s in r["scores"])
        foreign = " / ".join(str(s["foreign"]) for s in r["scores"])
        print(f"| four actors + 2 props + {a.ghosts} ghosts | {name} | {med:.0f} / {p99:.0f} / {mx:.0f} | {fitted} | {acc} | {foreign} |")
    for n in a.ghost_counts:
        for name, _ in builds:
            r = runs[name][0]["single"][str(n)]
            med, p99, mx = us_stats([x["single"][str(n)] for x in runs[name]], ["times_s"])
            s = r["score"]
            print(f"| one actor + {n} ghosts ({r['points']} points) | {name} | {med:.0f} / {p99:.0f} / {mx:.0f} | "
                  f"{s['fitted'] / len(r['times_s']):.1%} | {s['right'] / max(s['asked'], 1):.4f} | |")
    print()
    for name, _ in builds:
        med, p99, mx = us_stats([x["four"] for x in runs[name]], ["prop_times_s"])
        r = runs[name][0]["four"]
        print(f"props' ModelRecognizer on the four-actor cloud ({name}): median {med:.0f} us, p99 {p99:.0f} us; "
              f"found {r['props_found'] / (2 * len(r['times_s'])):.1%} of prop-frames")


if __name__ == "__main__":
    main()
