"""Labelling evaluation on labelled recordings: strip the labels, shuffle, add noise, hide markers,
add ghosts, run the fitter and count what it got right (issue 3; numbers in BENCHMARKS.md).

A limb joint in a frame is *right* when its point carries one of the joint's true labels; or,
when the fitter took no point, when none of the true markers was there to take, or the joint
stands in for a hidden true marker within ``stand_in_radius_mm`` (identity kept through the gap).
A *jump* is a frame-to-frame move of a joint that differs from the true joint's move (the mean of
its true markers) by more than ``jump_mm``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from . import _core

GHOST = -1
PADDING = -2


def corrupt_trial(
    points_mm: np.ndarray,
    rng: np.random.Generator,
    noise_mm: float = 0.3,
    hide_fraction: float = 0.0,
    ghosts_per_frame: int = 0,
    ghost_margin_mm: float = 150.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Unlabeled frames from labelled ones: (F, N, 3) -> frames (F, N + G, 3), NaN-padded, and
    ``source`` (F, N + G): the original marker index of each row, GHOST or PADDING.

    Every frame is shuffled; each marker is hidden with probability ``hide_fraction``; ghosts lie
    uniformly in the actor's bounding box grown by ``ghost_margin_mm``. Invalid input samples
    (NaN) count as hidden.
    """
    points_mm = np.asarray(points_mm, dtype=float)
    num_frames, num_markers, _ = points_mm.shape
    width = num_markers + ghosts_per_frame
    frames = np.full((num_frames, width, 3), np.nan)
    source = np.full((num_frames, width), PADDING, dtype=np.int64)
    for f in range(num_frames):
        valid = np.all(np.isfinite(points_mm[f]), axis=1)
        keep = np.where(valid & (rng.random(num_markers) >= hide_fraction))[0]
        seen = points_mm[f, keep] + rng.normal(0.0, noise_mm, (len(keep), 3))
        box = points_mm[f, valid]
        low, high = box.min(axis=0) - ghost_margin_mm, box.max(axis=0) + ghost_margin_mm
        ghosts = rng.uniform(low, high, (ghosts_per_frame, 3))
        rows = np.vstack([seen, ghosts])
        origin = np.concatenate([keep, np.full(ghosts_per_frame, GHOST)])
        order = rng.permutation(len(rows))
        frames[f, : len(rows)] = rows[order]
        source[f, : len(rows)] = origin[order]
    return frames, source


@dataclass
class LabellingReport:
    frames: int
    right_fraction: float                  # over every limb joint in every frame
    right_by_joint: dict[str, float]
    wrong_labels: dict[str, dict[str, int]]  # joint -> {label taken (or "none"/"ghost"): count}
    models_found: dict[str, float]         # fraction of frames each model was found in
    fitted_fraction: float                 # frames with status "fitted"
    jumps: list[tuple[str, int, float]] = field(default_factory=list)  # (joint, frame, mm)
    error_to_marker_mm: dict[str, float] = field(default_factory=dict)  # median |joint - nearest true marker (or band centre)|
    error_to_centre_mm: dict[str, float] = field(default_factory=dict)  # median |joint - PiG joint centre|

    def summary(self) -> str:
        lines = [
            f"{self.frames} frames: {100 * self.right_fraction:.2f} % of limb joints right, "
            f"{len(self.jumps)} jumps, fitted {100 * self.fitted_fraction:.1f} % of frames",
            "models found: " + ", ".join(f"{k} {100 * v:.1f} %" for k, v in self.models_found.items()),
        ]
        for joint, right in self.right_by_joint.items():
            wrong = self.wrong_labels.get(joint)
            lines.append(f"  {joint:13s} {100 * right:6.2f} %" + (f"  wrong: {wrong}" if wrong else ""))
        return "\n".join(lines)


def evaluate_labelling(
    fitter: _core.SkeletonFitter,
    frames: np.ndarray,
    source: np.ndarray,
    labels: Sequence[str],
    truth_mm: np.ndarray,
    limb_truth: Mapping[str, Sequence[str]],
    joint_centres_mm: Mapping[str, np.ndarray] | None = None,
    jump_mm: float = 50.0,
    stand_in_radius_mm: float = 20.0,
) -> LabellingReport:
    """Runs ``fitter.fit_trial(frames)`` and scores it against the truth.

    ``truth_mm``: (F, N, 3) the true markers in ``labels`` order; ``joint_centres_mm``: optional
    {joint name: (F, 3)} reference joint centres (e.g. Plug-in-Gait's).
    """
    out = fitter.fit_trial(frames)
    joint_index = {name: i for i, name in enumerate(_core.JOINT_NAMES)}
    label_index = {name: i for i, name in enumerate(labels)}
    num_frames = frames.shape[0]
    right_by_joint: dict[str, float] = {}
    wrong: dict[str, dict[str, int]] = {}
    jumps: list[tuple[str, int, float]] = []
    to_marker: dict[str, float] = {}
    to_centre: dict[str, float] = {}
    total_right = 0
    for joint, true_labels in limb_truth.items():
        j = joint_index[joint]
        true_rows = [label_index[t] for t in true_labels]
        positions = out["joints_mm"][:, j]
        right = 0
        marker_errors = []
        for f in range(num_frames):
            p = out["point_of_joint"][f, j]
            origin = int(source[f, p]) if p >= 0 else PADDING
            taken = labels[origin] if origin >= 0 else ("ghost" if origin == GHOST else None)
            visible = [r for r in true_rows if r in source[f]]
            hidden = [r for r in true_rows if r not in source[f]]
            position = positions[f]
            is_set = bool(np.all(np.isfinite(position)))
            # The right places: the true marker; for a band, either of its markers or their centre.
            places = truth_mm[f, true_rows]
            if len(true_rows) > 1:
                places = np.vstack([places, places.mean(axis=0)])
            if taken in true_labels:
                ok = True
                marker_errors.append(float(np.min(np.linalg.norm(places - position, axis=1))))
            elif taken is None:
                # Standing in for a hidden marker: near one of its right places.
                near_hidden = bool(hidden) and is_set and (
                    float(np.min(np.linalg.norm(places - position, axis=1))) <= stand_in_radius_mm
                )
                ok = near_hidden or (not visible and not is_set)
            else:
                ok = False
            right += ok
            if not ok:
                key = taken if taken is not None else ("none" if not is_set else "stand-in")
                wrong.setdefault(joint, {}).setdefault(key, 0)
                wrong[joint][key] += 1
        right_by_joint[joint] = right / num_frames
        total_right += right
        truth_joint = truth_mm[:, true_rows].mean(axis=1)
        step = np.diff(positions, axis=0) - np.diff(truth_joint, axis=0)
        excess = np.linalg.norm(step, axis=1)
        for f in np.where(np.isfinite(excess) & (excess > jump_mm))[0]:
            jumps.append((joint, int(f + 1), float(excess[f])))
        if marker_errors:
            to_marker[joint] = float(np.median(marker_errors))
        if joint_centres_mm and joint in joint_centres_mm:
            d = np.linalg.norm(positions - joint_centres_mm[joint], axis=1)
            if np.any(np.isfinite(d)):
                to_centre[joint] = float(np.nanmedian(d))
    models = [m.name for m in fitter.models]
    return LabellingReport(
        frames=num_frames,
        right_fraction=total_right / (num_frames * len(limb_truth)),
        right_by_joint=right_by_joint,
        wrong_labels=wrong,
        models_found={name: float(out["models_found"][:, i].mean()) for i, name in enumerate(models)},
        fitted_fraction=float(np.mean(out["status"] == 0)),
        jumps=jumps,
        error_to_marker_mm=to_marker,
        error_to_centre_mm=to_centre,
    )
