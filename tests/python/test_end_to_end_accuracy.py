"""End to end on simulator sessions rendered from the real walking trial: replay -> detect ->
reconstruct, scored against the simulator's ground truth (issue 2, "Done when")."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest

import irmocap
from irmocap import simulate

from conftest import volume_options

VISIBLE = simulate.BLOB_STATES.index("visible")


@dataclass
class Score:
    wanted: int = 0          # markers visible and separable (blob >= 3 px from any other) in >= 2 cameras
    found: int = 0           # of those, reconstructed within 5 mm
    errors_mm: list = field(default_factory=list)
    ghosts: int = 0          # output 3D points farther than 5 mm from every true marker
    ghosts_unflagged: int = 0
    ghosts_unflagged_undetectable: int = 0  # made only of points whose markers the other camera cannot see
    merged_pairs: int = 0    # pairs of overlapping visible markers (detector sees one blob)
    merged_flagged: int = 0
    between: int = 0         # 3D points reported between the two markers of a merged pair


def score_session(folder, reconstructor=None) -> Score:
    truth = simulate.load_truth(folder)
    blobs = truth.blobs
    ncam = len(truth.cameras)
    score = Score()
    kwargs = {"reconstructor": reconstructor} if reconstructor is not None else {}
    with irmocap.Session(source=f"replay:{folder}", **kwargs) as session:
        for fc in session:
            f = fc.index
            rec = fc.reconstruction
            positions, status = rec["positions"], rec["status"]
            true_mm = truth.positions_mm[f]
            frame_blobs = blobs[blobs["frame"] == f]
            separable = np.zeros((ncam, true_mm.shape[0]), bool)
            seen = np.zeros((ncam, true_mm.shape[0]), bool)
            for b in frame_blobs[(frame_blobs["marker"] >= 0) & (frame_blobs["state"] == VISIBLE)]:
                seen[b["camera"], b["marker"]] = True
                separable[b["camera"], b["marker"]] = b["min_gap_px"] >= 3.0
            for m in np.flatnonzero(separable.sum(axis=0) >= 2):
                score.wanted += 1
                if len(positions):
                    d = np.linalg.norm(positions - true_mm[m], axis=1).min()
                    if d <= 5.0:
                        score.found += 1
                        score.errors_mm.append(d)
            blob_lists = [fc.blobs(c) for c in range(ncam)]
            for i in range(len(positions)):
                if np.nanmin(np.linalg.norm(true_mm - positions[i], axis=1)) <= 5.0:
                    continue
                score.ghosts += 1
                if status[i] == irmocap.MARKER_AMBIGUOUS:
                    continue
                score.ghosts_unflagged += 1
                # Which true markers (or glints) made its 2D points, and can the other cameras
                # see them? A glint is seen by no other camera.
                undetectable = True
                for camera, index, _ in rec["views"][i]:
                    pixel = blob_lists[camera]["pixel"][index]
                    cam_blobs = frame_blobs[(frame_blobs["camera"] == camera) & (frame_blobs["state"] == VISIBLE)]
                    marker = cam_blobs["marker"][np.argmin(np.hypot(cam_blobs["u_px"] - pixel[0], cam_blobs["v_px"] - pixel[1]))]
                    others = [c for c, _, _ in rec["views"][i] if c != camera]
                    undetectable &= marker < 0 or not any(seen[c, marker] for c in others)
                score.ghosts_unflagged_undetectable += undetectable
            # Merged blobs: two visible markers whose discs overlap in one camera, at least 0.8
            # radius apart (closer is indistinguishable from one blob by shape).
            for camera in range(ncam):
                cam_blobs = frame_blobs[(frame_blobs["camera"] == camera) & (frame_blobs["state"] == VISIBLE)]
                by_marker = {int(b["marker"]): b for b in cam_blobs if b["marker"] >= 0}
                for b in cam_blobs:
                    other = by_marker.get(int(b["nearest_marker"]))
                    if b["marker"] < 0 or b["min_gap_px"] >= 0 or other is None or other["marker"] < b["marker"]:
                        continue
                    centres = np.hypot(b["u_px"] - other["u_px"], b["v_px"] - other["v_px"])
                    if centres < 0.8 * max(b["radius_px"], other["radius_px"]):
                        continue
                    score.merged_pairs += 1
                    detected = blob_lists[camera]
                    mid = ((b["u_px"] + other["u_px"]) / 2, (b["v_px"] + other["v_px"]) / 2)
                    if len(detected["pixel"]):
                        k = np.argmin(np.hypot(detected["pixel"][:, 0] - mid[0], detected["pixel"][:, 1] - mid[1]))
                        score.merged_flagged += bool(detected["merged"][k])
                        # No 3D point may be built from that blob.
                        score.between += sum(
                            1 for views in rec["views"] for c, index, _ in views if c == camera and index == k
                            and detected["merged"][k]
                        )
    return score


@pytest.fixture(scope="module")
def score_2cam(walk_2cam) -> Score:
    return score_session(walk_2cam, volume_options())


@pytest.fixture(scope="module")
def score_4cam(walk_4cam) -> Score:
    return score_session(walk_4cam, volume_options())


def test_two_cameras_reconstruct_99_percent_within_5mm_with_rms_below_half_a_millimetre(score_2cam):
    s = score_2cam
    assert s.wanted > 3000
    assert s.found / s.wanted >= 0.99, f"{s.found}/{s.wanted} markers reconstructed within 5 mm"
    rms = float(np.sqrt(np.mean(np.square(s.errors_mm))))
    assert rms <= 0.5, f"RMS 3D error {rms:.3f} mm"


def test_four_cameras_rms_below_0_3_mm(score_4cam):
    s = score_4cam
    assert s.found / s.wanted >= 0.99, f"{s.found}/{s.wanted}"
    rms = float(np.sqrt(np.mean(np.square(s.errors_mm))))
    assert rms <= 0.3, f"RMS 3D error {rms:.3f} mm"


def test_every_ghost_geometry_can_detect_is_flagged(score_2cam, score_4cam):
    for s in (score_2cam, score_4cam):
        assert s.ghosts > 0 or s is score_4cam  # two cameras always produce ghost candidates
        # A ghost left unflagged must be one no geometry can expose: both of its 2D points
        # belong to markers the other camera does not see (SYSTEM.md §2.4: "a marker seen in
        # one camera only can produce only ghosts"); model recognition has to reject those.
        assert s.ghosts_unflagged == s.ghosts_unflagged_undetectable, (
            f"{s.ghosts_unflagged - s.ghosts_unflagged_undetectable} detectable ghosts were not flagged"
        )
    assert score_2cam.ghosts_unflagged <= 0.01 * score_2cam.found


def test_merged_blobs_are_flagged_and_never_reported_as_a_marker_between(score_2cam):
    s = score_2cam
    assert s.merged_pairs >= 20, "the walking trial has wrist and head markers that merge"
    assert s.merged_flagged == s.merged_pairs
    assert s.between == 0


def test_lens_distortion_glints_and_dropped_markers(tmp_path):
    """Harder conditions: barrel distortion, static glints, 3 % of markers dropped at random.
    Distortion is removed from the centroids, so accuracy holds; glints only add ghost
    candidates, which are flagged."""
    scene = simulate.walking_scene()
    rig = simulate.thesis_rig(2, target_mm=simulate.walking_target_mm(scene), distortion=(-0.22, 0.09, 0.0005, -0.0003, 0.0))
    options = irmocap.SyntheticOptions(glints_per_camera=4, drop_probability=0.03, seed=7)
    folder = simulate.render_walking_session(tmp_path / "hard", rig=rig, options=options, max_frames=80)
    truth = simulate.load_truth(folder)
    assert np.sum(truth.blobs["state"] == simulate.BLOB_STATES.index("dropped")) > 50
    assert np.sum(truth.blobs["marker"] == -1) == 80 * 2 * 4
    s = score_session(folder, volume_options())
    assert s.found / s.wanted >= 0.99, f"{s.found}/{s.wanted}"
    assert float(np.sqrt(np.mean(np.square(s.errors_mm)))) <= 0.5
    assert s.ghosts_unflagged == s.ghosts_unflagged_undetectable
