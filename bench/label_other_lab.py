"""Label another lab's real trial with a marker set written as a user would, and score it.

Usage: python bench/label_other_lab.py --static S.trc --trial T.trc --markerset M.toml [--seeds 3] [--why]
       [--rom R.trc | --rom-frames K] [--cluster-tol-mm MM]

The data are not in the repository (licence and size): give the files' paths. BENCHMARKS.md
("labelling another lab's set") used the Hamner et al. 2010 running data of the OpenSim models
repository (opensim-org/opensim-models, Pipelines/Hamner/subject02_static.trc and the first 101
frames of subject02_running.trc) with bench/markersets/hamner2010.toml.

As a user would: `irmocap teach STATIC --markerset M --models --mocap` and `irmocap label TRIAL`
(the command line, in a scratch folder); then the acceptance protocol of
../shared/eval/check_labelling.py on the taught files: every frame's markers shuffled, 0.3 mm of
noise, in the harder conditions 10 % or 20 % hidden and 5 or 10 ghosts in the subject's bounding
box grown by 300 mm, fitted in order by one SkeletonFitter. The truth is the marker set's own
[joints] table: a limb joint (elbow, wrist, knee, ankle, metatarsal) counts where one of its
markers was seen in that frame and is right within 2 mm of it (or of the two markers' centre). A
jump: a joint moving > 50 mm between frames while its marker moved < 25 mm. Beyond the protocol:
a joint given in a frame where none of its markers was seen (it can only be another point), and,
with --why, per joint what was taken where it was wrong (a label, a ghost, no point: a
predicted joint, or nothing).

A joint that is a point of a limb cluster (markerset.toml `{ cluster = ..., at = [...] }`: a knee
whose epicondyle markers the static has and the motion lacks) is scored against its reference as
OpenSim makes it: the static's `at` markers' centre carried into each frame by a rigid fit
(Kabsch) of the cluster's markers, static to trial; counted where at least two of the cluster's
markers were seen.

With --rom R.trc, teaching is `irmocap teach STATIC --rom R.trc` (a labelled range of motion of the
subject); with --rom-frames K the trial's first K frames are that range of motion (as a user labels
the start of a session by hand) and frames K+1.. are labelled and scored.

Diagnostic (--teach-from-trial-frame N): teach with the Python API from the trial's frame N
instead of the static, to tell what the static's posture costs from what the marker set lacks.
Markers the trial does not have are carried from the static into frame N by a rigid fit of the
markers named with --carry (OpenSim's cluster practice): --carry "R.Knee.Lat,R.Ankle.Lat=R.Shank.Upper,
R.Shank.Front,R.Shank.Rear" (repeat per cluster); the others are left unseen.
"""
from __future__ import annotations

import argparse
import collections
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "python"))

import irmocap  # noqa: E402
from irmocap.labelled_trial import read_labelled_trial  # noqa: E402

CONDITIONS = [("clean", 0.0, 0), ("hide10+5ghosts", 0.10, 5), ("hide20+10ghosts", 0.20, 10)]
LIMB = ("elbow", "wrist", "knee", "ankle", "metatarsal")
TOL_MM = 2.0


def cli(*args: str) -> subprocess.CompletedProcess:
    """`irmocap ARGS` as a user runs it (this checkout's package)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT / "python"), COLUMNS="160")
    return subprocess.run([sys.executable, "-m", "irmocap.cli", *args], capture_output=True, text=True, env=env)


def perturb(points: np.ndarray, rng, hide: float, ghosts: int, noise_mm: float = 0.3):
    """As labelling.perturb: drop NaNs, hide a fraction, add noise and ghosts, shuffle. Returns
    the frame (M, 3) and, per row, the trial column it came from (-1: a ghost)."""
    idx = np.flatnonzero(~np.isnan(points[:, 0]))
    if hide > 0:
        idx = idx[rng.random(len(idx)) >= hide]
    P = points[idx] + rng.normal(0.0, noise_mm, (len(idx), 3))
    source = list(idx)
    if ghosts:
        lo, hi = P.min(0) - 300.0, P.max(0) + 300.0
        P = np.vstack([P, rng.uniform(lo, hi, (ghosts, 3))])
        source += [-1] * ghosts
    order = rng.permutation(len(P))
    return P[order], np.asarray(source)[order]


def rigid_fit(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation and translation taking points a (K, 3) onto b (Kabsch)."""
    ca, cb = a.mean(0), b.mean(0)
    u, _, vt = np.linalg.svd((a - ca).T @ (b - cb))
    d = np.sign(np.linalg.det(vt.T @ u.T))
    r = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    return r, cb - r @ ca


def frame_as_static(static, trial, frame: int, carry: list[str]) -> np.ndarray:
    """The static's labels with trial frame `frame`'s positions; the markers only the static has,
    carried by their cluster (--carry CARRIED=CLUSTER), else NaN."""
    S = static.positions_mm[np.flatnonzero(np.all(np.isfinite(static.positions_mm[:, :, 0]), axis=1))[0]]
    F = trial.positions_mm[frame]
    by_cluster = {}
    for spec in carry:
        carried, cluster = spec.split("=")
        for label in carried.split(","):
            by_cluster[label.strip()] = [c.strip() for c in cluster.split(",")]
    out = np.full((len(static.labels), 3), np.nan)
    for i, label in enumerate(static.labels):
        if label in trial.labels and np.isfinite(F[trial.labels.index(label), 0]):
            out[i] = F[trial.labels.index(label)]
        elif label in by_cluster:
            cluster = by_cluster[label]
            r, t = rigid_fit(np.array([S[static.labels.index(c)] for c in cluster]),
                             np.array([F[trial.labels.index(c)] for c in cluster]))
            out[i] = r @ S[i] + t
    return out


def cluster_references(static, trial, marker_set) -> dict[str, tuple[np.ndarray, list[int]]]:
    """Per cluster joint: its reference in every frame (F, 3; NaN where a cluster marker is missing)
    and the trial columns of its cluster's markers."""
    S = static.positions_mm[np.flatnonzero(np.all(np.isfinite(static.positions_mm[:, :, 0]), axis=1))[0]]
    models = {m.name: m for m in marker_set.models}
    out = {}
    for joint, cluster in marker_set.joint_clusters.items():
        markers = models[cluster].markers
        if not all(label in trial.labels for label in markers):
            continue
        columns = [trial.labels.index(label) for label in markers]
        local = np.array([S[static.labels.index(label)] for label in markers])
        point = np.mean([S[static.labels.index(label)] for label in marker_set.joints[joint]], axis=0)
        ref = np.full((len(trial.positions_mm), 3), np.nan)
        for f, P in enumerate(trial.positions_mm):
            if np.all(np.isfinite(P[columns, 0])):
                r, t = rigid_fit(local, P[columns])
                ref[f] = r @ point + t
        out[joint] = (ref, columns)
    return out


def score(trial, truth: dict[str, list[str]], models, config, rng, hide: float, ghosts: int, references=None,
          cluster_tol_mm: float = TOL_MM):
    """One run of the protocol over the trial's frames."""
    references = references or {}
    col = {label: i for i, label in enumerate(trial.labels)}
    fitter = irmocap.SkeletonFitter(models, config)
    asked = collections.Counter()
    right = collections.Counter()
    given_unseen = collections.Counter()  # joint given where none of its markers was seen
    wrong_took = collections.defaultdict(collections.Counter)  # joint -> what was taken where wrong
    unseen_took = collections.defaultdict(collections.Counter)
    jumps, prev, prev_truth, times_us = 0, {}, {}, []
    models_found = collections.Counter()
    for f, P in enumerate(trial.positions_mm):
        Q, source = perturb(P, rng, hide, ghosts)
        t0 = time.perf_counter()
        fit = fitter.fit(Q)
        times_us.append(1e6 * (time.perf_counter() - t0))
        for name, match in fitter.matches.items():
            models_found[name] += bool(match.found)
        kept = set(source[source >= 0].tolist())
        taken = fit.labels  # joint -> row of Q
        for joint, labels in truth.items():
            q = fit.skeleton[joint]
            q = None if q is None else np.asarray(q)
            row = taken.get(joint)
            what = "nothing" if q is None else ("no point" if row is None else
                                                ("a ghost" if source[row] < 0 else trial.labels[source[row]]))
            T = [P[col[label]] for label in labels if label in col and col[label] in kept]
            if joint in references:  # a cluster's point: its reference where the cluster was seen
                ref, columns = references[joint]
                T = [ref[f]] if np.isfinite(ref[f, 0]) and sum(c in kept for c in columns) >= 2 else []
            if not T:
                if q is not None:
                    given_unseen[joint] += 1
                    unseen_took[joint][what] += 1
                continue
            if len(T) == 2:
                T.append(0.5 * (T[0] + T[1]))
            asked[joint] += 1
            tol_mm = cluster_tol_mm if joint in references else TOL_MM
            if q is not None and min(np.linalg.norm(q - t) for t in T) <= tol_mm:
                right[joint] += 1
            else:
                wrong_took[joint][what] += 1
            if q is not None and prev.get(joint) is not None:
                if np.linalg.norm(q - prev[joint]) > 50.0 and np.linalg.norm(T[0] - prev_truth[joint]) < 25.0:
                    jumps += 1
            prev[joint], prev_truth[joint] = q, T[0]
    limb = [j for j in truth if j.endswith(LIMB)]
    limb_asked = sum(asked[j] for j in limb)
    return dict(asked=asked, right=right, given_unseen=given_unseen, wrong_took=wrong_took, unseen_took=unseen_took,
                limb_accuracy=sum(right[j] for j in limb) / max(limb_asked, 1), limb_asked=limb_asked, jumps=jumps,
                times_us=times_us, models_found=models_found, frames=len(trial.positions_mm))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--static", required=True, type=Path, help="the lab's labelled static trial (C3D/TRC)")
    ap.add_argument("--trial", required=True, type=Path, help="a labelled motion trial of the same subject")
    ap.add_argument("--markerset", required=True, type=Path, help="the set's markerset.toml")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--why", action="store_true", help="per joint: what was taken where it was wrong")
    ap.add_argument("--cluster-tol-mm", type=float, default=TOL_MM,
                    help="a cluster's point is right within this of its reference (the cluster's noise, levered over "
                         "the 200-400 mm to a knee or ankle, makes 2 mm strict)")
    ap.add_argument("--teach-from-trial-frame", type=int, default=None, metavar="N",
                    help="diagnostic: teach from the trial's frame N (Python API) instead of the static")
    ap.add_argument("--carry", action="append", default=[], metavar="A,B=C1,C2,C3",
                    help="with --teach-from-trial-frame: static-only markers A, B carried by cluster C1 C2 C3")
    ap.add_argument("--rom", type=Path, default=None,
                    help="a labelled range-of-motion trial of the subject, given to `irmocap teach --rom`")
    ap.add_argument("--rom-frames", type=int, default=None, metavar="K",
                    help="the trial's first K frames are the range of motion (`teach --rom`, as a user labels "
                         "the start of a session); the rest of the trial is labelled and scored")
    a = ap.parse_args()
    if a.rom is not None and a.rom_frames is not None:
        ap.error("give --rom or --rom-frames, not both")
    split = tempfile.TemporaryDirectory()
    if a.rom_frames is not None:
        whole = read_labelled_trial(a.trial)
        if not 0 < a.rom_frames < len(whole.positions_mm):
            ap.error(f"--rom-frames must lie in 1..{len(whole.positions_mm) - 1} ({a.trial.name} has "
                     f"{len(whole.positions_mm)} frames)")
        a.rom = Path(split.name) / f"rom_{a.trial.stem}.trc"
        rest = Path(split.name) / f"{a.trial.stem}_from_{a.rom_frames}.trc"
        irmocap.write_trc(a.rom, whole.labels, whole.positions_mm[:a.rom_frames], whole.rate_hz)
        irmocap.write_trc(rest, whole.labels, whole.positions_mm[a.rom_frames:], whole.rate_hz,
                          first_frame=a.rom_frames + 1)
        print(f"# range of motion: {a.trial.name} frames 1-{a.rom_frames}; labelled and scored: frames "
              f"{a.rom_frames + 1}-{len(whole.positions_mm)}")
        a.trial = rest
    print(f"# {platform.node()} {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
    print(f"# static {a.static}, trial {a.trial}, marker set {a.markerset}")
    with tempfile.TemporaryDirectory() as scratch:
        models_path, mocap_path = Path(scratch) / "models.toml", Path(scratch) / "subject.mocap"
        rom = ["--rom", str(a.rom)] if a.rom is not None else []
        taught = cli("teach", str(a.static), "--markerset", str(a.markerset), "--models", str(models_path),
                     "--mocap", str(mocap_path), *rom)
        print(f"$ irmocap teach {a.static.name} --markerset {a.markerset.name}"
              f"{' --rom ' + a.rom.name if a.rom is not None else ''} ... -> exit {taught.returncode}")
        print(taught.stdout.rstrip() or taught.stderr.rstrip())
        if taught.returncode != 0:
            return 1
        labelled = Path(scratch) / "labelled.trc"
        run = cli("label", str(a.trial), "--models", str(models_path), "--mocap", str(mocap_path), "--out", str(labelled))
        print(f"$ irmocap label {a.trial.name} ... -> exit {run.returncode}")
        print(run.stdout.rstrip() or run.stderr.rstrip())
        models = irmocap.load_models(models_path)
        config = irmocap.MocapConfig.load(mocap_path)
    marker_set = irmocap.MarkerSet.load(a.markerset)
    if a.teach_from_trial_frame is not None:
        static = read_labelled_trial(a.static)
        points = frame_as_static(static, read_labelled_trial(a.trial), a.teach_from_trial_frame, a.carry)
        taught = irmocap.teach_from_labelled_static(marker_set, static.labels, points)
        models, config = taught["models"], taught["config"]
        print(f"# diagnostic: models and actor taught from trial frame {a.teach_from_trial_frame}, not the static")
    truth = {joint: list(labels) for joint, labels in marker_set.joints.items()}
    if config.hip_centres:  # the legs start at the hip joint centres: no marker is the hip joint
        truth = {j: ls for j, ls in truth.items() if not j.endswith("_hip")}
        print("# hips: at the hip joint centres (hip_centres), no marker to score them against")
    trial = read_labelled_trial(a.trial)
    references = cluster_references(read_labelled_trial(a.static), trial, marker_set)
    if references:
        print(f"# {', '.join(references)}: points of limb clusters, scored against the static's markers carried by "
              "their cluster (a rigid fit per frame)")
    absent = {j: ls for j, ls in truth.items() if not any(label in trial.labels for label in ls) and j not in references}
    if absent:
        print(f"# the trial never has the markers of {', '.join(absent)}: those joints are not asked; a joint "
              "given there is another point (counted as 'given, marker not in the frame')")
    failed = False
    for cond, hide, ghosts in CONDITIONS:
        runs = [score(trial, truth, models, config, np.random.default_rng(seed), hide, ghosts, references, a.cluster_tol_mm)
                for seed in range(a.seeds if hide > 0 else 1)]
        accs = [r["limb_accuracy"] for r in runs]
        times = np.concatenate([r["times_us"] for r in runs])
        jumps = sum(r["jumps"] for r in runs)
        print(f"{a.trial.name} {cond}: limb accuracy min {min(accs):.4f} mean {np.mean(accs):.4f} over "
              f"{runs[0]['limb_asked']} joint-frames, jumps {jumps}, fit median {np.median(times):.1f} us "
              f"p99 {np.percentile(times, 99):.1f} us ({runs[0]['frames']} frames, {len(runs)} seeds)")
        frames = runs[0]["frames"] * len(runs)
        found = collections.Counter()
        for r in runs:
            found.update(r["models_found"])
        print("  models found: " + ", ".join(f"{m} {100.0 * n / frames:.1f} %" for m, n in found.items()))
        for joint in truth:
            asked = sum(r["asked"][joint] for r in runs)
            right = sum(r["right"][joint] for r in runs)
            unseen = sum(r["given_unseen"][joint] for r in runs)
            line = f"  {joint:13s} " + (f"{right}/{asked} = {100.0 * right / asked:5.1f} %" if asked else "not asked")
            if unseen:
                took = collections.Counter()
                for r in runs:
                    took.update(r["unseen_took"][joint])
                line += f"; given, marker not in the frame: {unseen} ({', '.join(f'{k} {n}' for k, n in took.most_common(4))})"
            if a.why and asked > right:
                took = collections.Counter()
                for r in runs:
                    took.update(r["wrong_took"][joint])
                line += f"; wrong: {', '.join(f'{k} {n}' for k, n in took.most_common(4))}"
            print(line)
        if cond != "hide20+10ghosts":
            failed |= min(accs) < (0.995 if cond == "clean" else 0.97) or (cond != "clean" and jumps > 0)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
