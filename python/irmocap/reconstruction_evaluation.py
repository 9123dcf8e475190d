"""Reconstruction scored against the simulator's truth: replay a rendered session (detect ->
reconstruct) and count, per frame, which true markers came out in 3D and which 3D points are
ghosts (issues 2 and 15; numbers in BENCHMARKS.md).

Two sets of *wanted* markers:

* ``separable``: visible, and its blob at least 3 px (edge to edge) from every other blob in at
  least two cameras: markers the plain detector can always tell apart;
* ``distinct``: visible, and its centre at least 3 px from every other visible blob's centre in
  at least two cameras, even where the blobs touch (merged blobs that a splitter can take apart).

"Visible" means at least half of the disc: where the body hides more of it (the simulator's
``partial_occlusion``), what is left is a sliver no detector can centre. A disc that reaches into
the rig's mask of static reflections (``irmocap mask``) is not seen by that camera: the mask hides
it as the reflection it covers does.

A wanted marker is *found* when a 3D point lies within 5 mm of it. A 3D point farther than 5 mm
from every true marker is a *ghost*. A marker the splitter took out of a merged blob is a *wrong
split* when its centre lies more than 1 px from every true blob centre in its image; a confirmed
3D point with a wrong split among its views is counted in ``confirmed_wrong_splits``; the same for
the markers the detector recentred as one cut disc (``truncated``, not split) in
``confirmed_wrong_recentred``. A marker the
reconstruction continued along one camera's ray (``MARKER_PREDICTED``) is counted in ``continued``,
and in ``continued_wrong`` when it lies farther than 5 mm from every true marker (never a ghost).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import _core, simulate

FOUND_WITHIN_MM = 5.0
WRONG_SPLIT_PX = 1.0
MIN_VISIBLE_FRACTION = 0.5  # of a disc the body partly hides: less is a sliver no detector can centre
MIN_SEPARATION_PX = 3.0
_VISIBLE = simulate.BLOB_STATES.index("visible")


@dataclass
class ReconstructionScore:
    separable: int = 0       # wanted by blob gap >= 3 px in >= 2 cameras
    separable_found: int = 0
    distinct: int = 0        # wanted by centre distance >= 3 px in >= 2 cameras
    distinct_found: int = 0
    errors_mm: list = field(default_factory=list)           # of the found separable markers
    distinct_errors_mm: list = field(default_factory=list)  # of the found distinct markers
    ghosts: int = 0            # 3D points farther than 5 mm from every true marker
    ghosts_unflagged: int = 0  # of those, confirmed
    ghosts_unflagged_undetectable: int = 0  # made only of 2D points whose markers the other views cannot see
    split_markers: int = 0     # 2D markers taken out of merged blobs
    split_errors_px: list = field(default_factory=list)  # each one's distance to the nearest true centre
    wrong_splits: int = 0      # split markers farther than 1 px from every true centre
    confirmed_wrong_splits: int = 0  # confirmed 3D points with a wrong split among their views
    recentred_markers: int = 0  # 2D markers recentred as one cut disc (truncated, not split), or merged blobs that may be one
    wrong_recentred: int = 0    # of those, farther than 1 px from every true centre
    confirmed_wrong_recentred: int = 0  # confirmed 3D points with a wrong recentred marker among their views
    merged_pairs: int = 0      # pairs of overlapping visible markers at least 0.8 radius apart (one blob)
    merged_flagged: int = 0    # of those, the detector's blob nearest their middle is flagged merged or split
    between: int = 0           # 3D views on a merged (unsplit) blob
    continued: int = 0         # markers continued along one camera's ray from the prediction
    continued_wrong: int = 0   # of those, farther than 5 mm from every true marker

    @property
    def separable_recall(self) -> float:
        return self.separable_found / max(1, self.separable)

    @property
    def distinct_recall(self) -> float:
        return self.distinct_found / max(1, self.distinct)

    @property
    def split_rms_px(self) -> float:
        e = [x for x in self.split_errors_px if x <= WRONG_SPLIT_PX]
        return float(np.sqrt(np.mean(np.square(e)))) if e else float("nan")

    @property
    def rms_mm(self) -> float:
        return float(np.sqrt(np.mean(np.square(self.errors_mm)))) if self.errors_mm else float("nan")

    @property
    def distinct_rms_mm(self) -> float:
        e = self.distinct_errors_mm
        return float(np.sqrt(np.mean(np.square(e)))) if e else float("nan")


def _nearest_centre_px(cam_blobs: np.ndarray) -> np.ndarray:
    """For each visible blob (marker or glint) of one camera image: the distance to the nearest
    other visible blob's centre (inf when alone)."""
    uv = np.stack([cam_blobs["u_px"], cam_blobs["v_px"]], axis=1)
    if len(uv) < 2:
        return np.full(len(uv), np.inf)
    d = np.linalg.norm(uv[:, None, :] - uv[None, :, :], axis=2)
    np.fill_diagonal(d, np.inf)
    return d.min(axis=1)


def score_session(
    folder: str | Path, reconstructor: _core.ReconstructorOptions | None = None, **session_kwargs
) -> ReconstructionScore:
    """Replays the simulator session in `folder` and scores every frame against its truth."""
    truth = simulate.load_truth(folder)
    blobs = truth.blobs
    num_cameras = len(truth.cameras)
    score = ReconstructionScore()
    kwargs = dict(session_kwargs)
    if reconstructor is not None:
        kwargs["reconstructor"] = reconstructor
    with _core.Session(source=f"replay:{folder}", **kwargs) as session:
        masks = [session.rig[c].mask for c in range(len(session.rig))]
        for fc in session:
            _score_frame(fc, truth, blobs[blobs["frame"] == fc.index], num_cameras, score, masks)
    return score


def distance_to_mask_px(rects: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Distance (px) from each point to the nearest masked pixel of (N, 4) rectangles; inf if none."""
    x, y = np.asarray(x, float)[:, None], np.asarray(y, float)[:, None]
    if len(rects) == 0:
        return np.full(x.shape[0], np.inf)
    dx = np.maximum(np.maximum(rects[None, :, 0] - 0.5 - x, x - rects[None, :, 2] - 0.5), 0.0)
    dy = np.maximum(np.maximum(rects[None, :, 1] - 0.5 - y, y - rects[None, :, 3] - 0.5), 0.0)
    return np.hypot(dx, dy).min(axis=1)


def _score_frame(fc, truth, frame_blobs, num_cameras: int, score: ReconstructionScore, masks) -> None:
    rec = fc.reconstruction
    positions, status = rec["positions"], rec["status"]
    true_mm = truth.positions_mm[fc.index]
    num_markers = true_mm.shape[0]
    separable = np.zeros((num_cameras, num_markers), bool)
    distinct = np.zeros((num_cameras, num_markers), bool)
    seen = np.zeros((num_cameras, num_markers), bool)
    visible_by_camera = []
    masked_markers = []  # per camera: the markers whose disc reaches into the mask
    for camera in range(num_cameras):
        cam_blobs = frame_blobs[(frame_blobs["camera"] == camera) & (frame_blobs["state"] == _VISIBLE)]
        visible_by_camera.append(cam_blobs)
        nearest = _nearest_centre_px(cam_blobs)
        on_mask = distance_to_mask_px(masks[camera], cam_blobs["u_px"], cam_blobs["v_px"]) <= cam_blobs["radius_px"]
        masked_markers.append({int(m) for m in cam_blobs["marker"][on_mask]})
        for b, centre_gap, masked in zip(cam_blobs, nearest, on_mask):
            if b["marker"] < 0 or masked:
                continue
            seen[camera, b["marker"]] = True
            if b["visible_fraction"] < MIN_VISIBLE_FRACTION:
                continue
            separable[camera, b["marker"]] = b["min_gap_px"] >= MIN_SEPARATION_PX
            distinct[camera, b["marker"]] = centre_gap >= MIN_SEPARATION_PX
    distance_to_output = (
        np.linalg.norm(positions[None, :, :] - true_mm[:, None, :], axis=2).min(axis=1)
        if len(positions) else np.full(num_markers, np.inf)
    )
    for m in np.flatnonzero(separable.sum(axis=0) >= 2):
        score.separable += 1
        if distance_to_output[m] <= FOUND_WITHIN_MM:
            score.separable_found += 1
            score.errors_mm.append(float(distance_to_output[m]))
    for m in np.flatnonzero(distinct.sum(axis=0) >= 2):
        score.distinct += 1
        if distance_to_output[m] <= FOUND_WITHIN_MM:
            score.distinct_found += 1
            score.distinct_errors_mm.append(float(distance_to_output[m]))

    detected = [fc.blobs(c) for c in range(num_cameras)]
    wrong_split, wrong_recentred = [], []
    for camera, d in enumerate(detected):
        cam_blobs = visible_by_camera[camera]
        wrong = np.zeros(len(d["pixel"]), bool)
        for k in np.flatnonzero(d["split"]):
            error = np.hypot(cam_blobs["u_px"] - d["pixel"][k, 0], cam_blobs["v_px"] - d["pixel"][k, 1]).min() \
                if len(cam_blobs) else np.inf
            score.split_markers += 1
            score.split_errors_px.append(float(error))
            wrong[k] = error > WRONG_SPLIT_PX
        score.wrong_splits += int(wrong.sum())
        wrong_split.append(wrong)
        # One marker whose blob is cut (a limb, the image edge, the mask), centred on its whole disc;
        # and a merged blob that may be one cut disc at its centroid (merged, not truncated, with an
        # uncertainty: Marker2D::MayBeOneCutDisc), which 3D points may use too.
        off = np.zeros(len(d["pixel"]), bool)
        may_be_one = d["merged"] & ~d["truncated"] & (d["uncertainty_px"] > 0)
        for k in np.flatnonzero((d["truncated"] & ~d["split"] & ~d["merged"]) | may_be_one):
            error = np.hypot(cam_blobs["u_px"] - d["pixel"][k, 0], cam_blobs["v_px"] - d["pixel"][k, 1]).min() \
                if len(cam_blobs) else np.inf
            score.recentred_markers += 1
            off[k] = error > WRONG_SPLIT_PX
        score.wrong_recentred += int(off.sum())
        wrong_recentred.append(off)
    for i in np.flatnonzero(status == _core.MARKER_CONFIRMED):
        score.confirmed_wrong_splits += any(wrong_split[c][k] for c, k, _ in rec["views"][i])
        score.confirmed_wrong_recentred += any(wrong_recentred[c][k] for c, k, _ in rec["views"][i])
    for i in range(len(positions)):
        near_a_marker = np.nanmin(np.linalg.norm(true_mm - positions[i], axis=1)) <= FOUND_WITHIN_MM
        if status[i] == _core.MARKER_PREDICTED:
            score.continued += 1
            score.continued_wrong += not near_a_marker
            continue
        if near_a_marker:
            continue
        score.ghosts += 1
        if status[i] == _core.MARKER_AMBIGUOUS:
            continue
        score.ghosts_unflagged += 1
        views = rec["views"][i]
        # Which true markers (or glints) made its 2D points, and can its other views see them?
        undetectable = True
        for camera, index, _ in views:
            pixel = detected[camera]["pixel"][index]
            cam_blobs = visible_by_camera[camera]
            marker = cam_blobs["marker"][np.argmin(np.hypot(cam_blobs["u_px"] - pixel[0], cam_blobs["v_px"] - pixel[1]))]
            others = [c for c, _, _ in views if c != camera]
            undetectable &= marker < 0 or not any(seen[c, marker] for c in others)
        score.ghosts_unflagged_undetectable += undetectable

    # Merged blobs: two visible markers whose discs overlap in one camera, at least 0.8 radius
    # apart (closer is indistinguishable from one blob by its shape).
    for camera in range(num_cameras):
        cam_blobs = visible_by_camera[camera]
        by_marker = {int(b["marker"]): b for b in cam_blobs if b["marker"] >= 0}
        found = detected[camera]
        for b in cam_blobs:
            other = by_marker.get(int(b["nearest_marker"]))
            if b["marker"] < 0 or b["min_gap_px"] >= 0 or other is None or other["marker"] < b["marker"]:
                continue
            if {int(b["marker"]), int(other["marker"])} & masked_markers[camera]:
                continue  # the mask hides (part of) the pair
            centres = np.hypot(b["u_px"] - other["u_px"], b["v_px"] - other["v_px"])
            if centres < 0.8 * max(b["radius_px"], other["radius_px"]) or not len(found["pixel"]):
                continue
            score.merged_pairs += 1
            mid = ((b["u_px"] + other["u_px"]) / 2, (b["v_px"] + other["v_px"]) / 2)
            k = int(np.argmin(np.hypot(found["pixel"][:, 0] - mid[0], found["pixel"][:, 1] - mid[1])))
            score.merged_flagged += bool(found["merged"][k] or found["split"][k])
            if found["merged"][k] and not (not found["truncated"][k] and found["uncertainty_px"][k] > 0):
                # an unsplit merged blob is no marker: no 3D point may use it (but one that may be one cut disc)
                score.between += sum(1 for views in rec["views"] for c, index, _ in views if c == camera and index == k)
