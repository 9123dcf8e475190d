"""Two real subjects in one volume (issue 20): two Plug-in-Gait walks of different subjects from
../shared/data/real, the second turned to walk the other way and time-shifted so that the two
pass each other, their centres `--apart-mm` apart at the closest. Each actor is taught from its
own static (../shared/eval/check_labelling.py's adapter: plug_in_gait.teach_from_static) and
scored with ../shared/eval/labelling.py's JOINT_TRUTH rule (a limb joint right within 2 mm of
its true marker, where that marker was seen), once alone (a SkeletonFitter on its own markers
and ghosts) and once beside the other (a MultiActorFitter on both clouds, shuffled together).
Also counts every joint or model marker of one actor taken from the other actor's markers.

Usage: python bench/two_actors_real.py [--data ../shared/data/real] [--apart-mm 300] [--seed 0] [--repeats 3]
Times are from Python (fit() with its array conversion), per frame the fastest of --repeats runs.
tests/python/test_multi_actor_fitter.py imports this module (the scene and the scorer).
"""
from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

SHARED = Path(__file__).resolve().parents[2] / "shared"
EVAL = SHARED / "eval"
REAL = SHARED / "data" / "real"
# (trial, its static trial) per actor
PAIR = (("PiG_Motion-FlatFoot-One.c3d", "PiG_Calibration-FlatFoot-One.c3d"), ("HC038A27.c3d", "HC038A01.c3d"))
CONDITIONS = [("clean", 0.0, 0), ("hide10+5ghosts", 0.10, 5)]


def eval_modules():
    sys.path.insert(0, str(EVAL))
    try:
        import check_labelling
        import labelling
        import mocapdata
    finally:
        sys.path.remove(str(EVAL))
    return check_labelling, labelling, mocapdata


@dataclass
class Subject:
    name: str
    points: np.ndarray  # (F, N, 3) mm, NaN = gap, in the shared volume
    labels: list[str]
    static_labels: list[str]
    static: np.ndarray  # (N, 3) the static frame (its own lab's coordinates)


@dataclass
class Scene:
    subjects: list[Subject]
    closest_centre_mm: float = 0.0
    closest_marker_mm: float = 0.0
    frames: int = 0


def _centres(points):
    return np.nanmean(points, axis=1)  # (F, 3)


def _rot_z(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def make_scene(apart_mm=300.0, data=REAL):
    """Both walks over their common length; the second turned about the vertical to walk against
    the first and moved so that at the middle frame its centre is `apart_mm` beside the first's."""
    check_labelling, _, mocapdata = eval_modules()
    subjects = []
    for trial, static_trial in PAIR:
        points, labels, _ = mocapdata.load(str(data / trial))
        static_points, static_labels, _ = mocapdata.load(str(data / static_trial))
        subjects.append(Subject(trial.split(".")[0], points, list(labels), list(static_labels),
                                check_labelling.static_frame(static_points)))
    a, b = subjects
    frames = min(len(a.points), len(b.points))
    a.points, b.points = a.points[:frames], b.points[:frames]
    ca, cb = _centres(a.points), _centres(b.points)
    da, db = ca[-1] - ca[0], cb[-1] - cb[0]
    turn = np.arctan2(-da[1], -da[0]) - np.arctan2(db[1], db[0])
    R = _rot_z(turn)
    mid = frames // 2
    side = np.array([-da[1], da[0], 0.0]) / np.hypot(da[0], da[1])
    target = ca[mid] + apart_mm * side
    shift = target - R @ cb[mid]
    shift[2] = 0.0  # both stay on the floor
    b.points = b.points @ R.T + shift
    cb = _centres(b.points)
    scene = Scene(subjects, frames=frames)
    scene.closest_centre_mm = float(np.nanmin(np.linalg.norm((ca - cb)[:, :2], axis=1)))
    scene.closest_marker_mm = float(min(
        np.nanmin(np.linalg.norm(a.points[f][:, None, :] - b.points[f][None, :, :], axis=2)) for f in range(frames)))
    return scene


def perturbed_frames(scene, hide, ghosts, seed):
    """Per frame and subject: its markers as labelling.perturb gives them (shuffled, noise, hidden),
    its ghosts (uniform in its box grown by 300 mm, as labelling.perturb draws them) and the kept
    marker indices. Drawn once, so the single- and two-actor runs see the same frames."""
    _, labelling, _ = eval_modules()
    rng = np.random.default_rng(seed)
    out = []
    for f in range(scene.frames):
        per_subject = []
        for s in scene.subjects:
            P, kept = labelling.perturb(s.points[f], rng, hide=hide, return_kept=True)
            G = np.empty((0, 3))
            if ghosts and len(P):
                G = rng.uniform(P.min(0) - 300.0, P.max(0) + 300.0, (ghosts, 3))
            per_subject.append((P, G, kept))
        out.append(per_subject)
    return out


@dataclass
class Score:
    right: int = 0
    asked: int = 0
    foreign: int = 0  # joints or model markers taken from the other subject's markers
    times_s: list = field(default_factory=list)

    @property
    def limb_accuracy(self):
        return self.right / max(self.asked, 1)


def _score_joints(labelling, subject, frame_points, kept, fit, score):
    L = {l: i for i, l in enumerate(subject.labels)}
    sk = fit.skeleton
    for j, labs in labelling.JOINT_TRUTH.items():
        if j not in labelling.LIMB_JOINTS:
            continue
        T = [frame_points[L[l]] for l in labs if l in L and L[l] in kept]
        if not T:
            continue
        if len(T) == 2:
            T.append(0.5 * (T[0] + T[1]))
        score.asked += 1
        q = sk[j]
        if q is not None and min(np.linalg.norm(np.asarray(q) - t) for t in T) <= 2.0:
            score.right += 1


def _teach(subject):
    from irmocap import plug_in_gait

    return plug_in_gait.teach_from_static(subject.static_labels, subject.static)


def run_single(scene, frames, index):
    """One subject alone: a SkeletonFitter on its own markers and ghosts."""
    import irmocap

    _, labelling, _ = eval_modules()
    s = scene.subjects[index]
    models, config = _teach(s)
    fitter = irmocap.SkeletonFitter(models, config)
    score = Score()
    rng = np.random.default_rng(1000 + index)
    for f, per_subject in enumerate(frames):
        P, G, kept = per_subject[index]
        Q = np.vstack([P, G])
        Q = Q[rng.permutation(len(Q))]
        t0 = time.perf_counter()
        fit = fitter.fit(Q)
        score.times_s.append(time.perf_counter() - t0)
        _score_joints(labelling, s, s.points[f], kept, fit, score)
    return score


def run_together(scene, frames):
    """Both subjects in one cloud (markers and ghosts shuffled together): a MultiActorFitter.
    Returns a Score per subject (times: the whole frame's fit, in the first)."""
    import irmocap

    _, labelling, _ = eval_modules()
    actors = {s.name: _teach(s) for s in scene.subjects}
    fitter = irmocap.MultiActorFitter(actors)
    scores = [Score() for _ in scene.subjects]
    rng = np.random.default_rng(2000)
    for f, per_subject in enumerate(frames):
        parts = [np.vstack([P, G]) for P, G, _ in per_subject]
        # who each row is: subject index for its markers, -1 for a ghost
        origin = np.concatenate([np.r_[np.full(len(P), i), np.full(len(G), -1)]
                                 for i, (P, G, _) in enumerate(per_subject)])
        Q = np.vstack(parts)
        order = rng.permutation(len(Q))
        Q, origin = Q[order], origin[order]
        t0 = time.perf_counter()
        fits = fitter.fit(Q)
        scores[0].times_s.append(time.perf_counter() - t0)
        for i, s in enumerate(scene.subjects):
            fit = fits[s.name]
            _score_joints(labelling, s, s.points[f], per_subject[i][2], fit, scores[i])
            taken = [p for p in fit.point_of_joint if p >= 0]
            for match in fitter.matches(s.name).values():
                taken += [p for p in match.point_of_marker if p >= 0]
            scores[i].foreign += sum(1 for p in taken if origin[p] not in (i, -1))
    return scores


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", type=Path, default=REAL)
    ap.add_argument("--apart-mm", type=float, default=300.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=3,
                    help="runs per configuration; a frame's time is its fastest run (the fit is deterministic: "
                         "the slower runs are the machine's other work)")
    a = ap.parse_args()
    scene = make_scene(a.apart_mm, a.data)
    print(f"{scene.frames} frames; centres at the closest {scene.closest_centre_mm:.0f} mm apart, "
          f"closest markers {scene.closest_marker_mm:.0f} mm")
    for cond, hide, ghosts in CONDITIONS:
        frames = perturbed_frames(scene, hide, ghosts, a.seed)
        runs = [run_together(scene, frames) for _ in range(a.repeats)]
        together = runs[0]
        us = 1e6 * np.min([r[0].times_s for r in runs], axis=0)
        singles_us = []
        for i, s in enumerate(scene.subjects):
            alone_runs = [run_single(scene, frames, i) for _ in range(a.repeats)]
            alone = alone_runs[0]
            singles_us.append(1e6 * np.min([r.times_s for r in alone_runs], axis=0))
            print(f"{cond} {s.name}: limb accuracy alone {alone.limb_accuracy:.4f}, beside the other "
                  f"{together[i].limb_accuracy:.4f}, joints/markers from the other {together[i].foreign}")
        for i, s in enumerate(scene.subjects):
            print(f"{cond} fit alone {s.name}: median {np.median(singles_us[i]):.0f} us, p99 "
                  f"{np.percentile(singles_us[i], 99):.0f} us per frame")
        print(f"{cond} fit both (MultiActorFitter): median {np.median(us):.0f} us, p99 {np.percentile(us, 99):.0f} us per frame")


if __name__ == "__main__":
    main()
