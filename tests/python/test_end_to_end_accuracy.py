"""End to end on simulator sessions rendered from the real walking trial: replay -> detect ->
reconstruct, scored against the simulator's ground truth (issue 2, "Done when")."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import irmocap
from irmocap import simulate
from irmocap.reconstruction_evaluation import ReconstructionScore, score_session

from conftest import volume_options

REAL = Path(__file__).resolve().parents[3] / "shared" / "data" / "real"


@pytest.fixture(scope="module")
def score_2cam(walk_2cam) -> ReconstructionScore:
    return score_session(walk_2cam, volume_options())


@pytest.fixture(scope="module")
def score_4cam(walk_4cam) -> ReconstructionScore:
    return score_session(walk_4cam, volume_options())


def test_two_cameras_reconstruct_99_percent_within_5mm_with_rms_below_half_a_millimetre(score_2cam):
    s = score_2cam
    assert s.separable > 3000
    assert s.separable_recall >= 0.99, f"{s.separable_found}/{s.separable} markers reconstructed within 5 mm"
    assert s.rms_mm <= 0.5, f"RMS 3D error {s.rms_mm:.3f} mm"


def test_four_cameras_rms_below_0_3_mm(score_4cam):
    s = score_4cam
    assert s.separable_recall >= 0.99, f"{s.separable_found}/{s.separable}"
    assert s.rms_mm <= 0.3, f"RMS 3D error {s.rms_mm:.3f} mm"


def test_every_ghost_geometry_can_detect_is_flagged(score_2cam, score_4cam):
    for s in (score_2cam, score_4cam):
        assert s.ghosts > 0 or s is score_4cam  # two cameras always produce ghost candidates
        # A ghost left unflagged must be one no geometry can expose: both of its 2D points
        # belong to markers the other camera does not see (SYSTEM.md §2.4: "a marker seen in
        # one camera only can produce only ghosts"); model recognition has to reject those.
        assert s.ghosts_unflagged == s.ghosts_unflagged_undetectable, (
            f"{s.ghosts_unflagged - s.ghosts_unflagged_undetectable} detectable ghosts were not flagged"
        )
    assert score_2cam.ghosts_unflagged <= 0.01 * score_2cam.separable_found


def test_merged_blobs_are_split_or_flagged_and_never_reported_as_a_marker_between(score_2cam):
    s = score_2cam
    assert s.merged_pairs >= 20, "the walking trial has wrist and head markers that merge"
    assert s.merged_flagged == s.merged_pairs
    assert s.between == 0


@pytest.mark.parametrize("cameras, min_recall", [(2, 0.99), (4, 0.995)])
def test_touching_markers_are_split_and_reconstructed(cameras, min_recall, walk_2cam, walk_4cam, score_2cam, score_4cam):
    """Issue 15: markers whose centres are >= 3 px apart in >= 2 cameras are reconstructed even
    where their blobs touch, and no confirmed 3D point uses a wrong split."""
    s = score_2cam if cameras == 2 else score_4cam
    assert s.split_markers > 300, "the walk has touching wrist, foot and head markers"
    assert s.distinct_recall >= min_recall, f"{s.distinct_found}/{s.distinct} markers reconstructed within 5 mm"
    assert s.distinct_rms_mm <= 0.5
    assert s.wrong_splits <= 0.005 * s.split_markers, f"{s.wrong_splits} of {s.split_markers} split markers off their centre"
    assert s.confirmed_wrong_splits == 0
    assert s.split_rms_px <= 0.15


@pytest.mark.skipif(not (REAL / "HC038A11.c3d").exists(), reason="needs ../shared/data/real")
def test_touching_markers_of_a_child_of_another_lab(tmp_path):
    """The same on another lab's walk (a child: smaller, closer markers), with 2 % dropout."""
    trial = simulate.labelled_walk(REAL / "HC038A11.c3d")
    options = irmocap.SyntheticOptions(drop_probability=0.02, seed=3)
    folder = simulate.render_walking_session(tmp_path / "child", num_cameras=2, options=options, trial=trial)
    s = score_session(folder, volume_options())
    assert s.distinct > 3000 and s.split_markers > 300
    assert s.distinct_recall >= 0.99, f"{s.distinct_found}/{s.distinct}"
    assert s.distinct_rms_mm <= 0.5
    assert s.confirmed_wrong_splits == 0
    assert s.ghosts_unflagged == s.ghosts_unflagged_undetectable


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
    assert s.separable_recall >= 0.99, f"{s.separable_found}/{s.separable}"
    assert s.rms_mm <= 0.5
    assert s.ghosts_unflagged == s.ghosts_unflagged_undetectable


def test_real_image_effects_render_and_no_wrong_split_is_confirmed_behind_the_body(tmp_path):
    """Issue 15, item 3: the simulator's real-image effects. With the body hiding parts of discs,
    saturated blobs, vignetting, hot pixels and a 2 ms exposure, crescents appear in the truth,
    and no confirmed 3D point is built from a wrong split (recall itself drops there: the
    2-camera VGA walk's markers are 1-2 px in radius, too small to tell a crescent from two
    touching markers by shape; BENCHMARKS.md has the figures)."""
    options = irmocap.SyntheticOptions(
        drop_probability=0.02, seed=5, partial_occlusion=True, exposure_s=0.002, marker_peak=400.0,
        vignetting=0.3, hot_pixels_per_camera=20)
    folder = simulate.render_walking_session(tmp_path / "effects", options=options, max_frames=60)
    truth = simulate.load_truth(folder)
    visible = truth.blobs[(truth.blobs["marker"] >= 0) & (truth.blobs["state"] == simulate.BLOB_STATES.index("visible"))]
    partly = np.sum(visible["visible_fraction"] < 1.0)
    assert partly > 0.03 * len(visible), f"{partly} of {len(visible)} discs partly hidden"
    s = score_session(folder, volume_options())
    assert s.split_markers > 50
    assert s.confirmed_wrong_splits == 0
    assert s.separable_recall >= 0.8
    with pytest.raises(ValueError, match="exposure_s"):
        irmocap.SyntheticOptions(exposure_s=1.0)


def test_the_prediction_keeps_markers_the_body_partly_hides(tmp_path):
    """Issue 15, item 2: the previous frames' markers, predicted into each camera, tell a marker
    whose disc a limb cuts (its blob looks like two merged markers) from a pair: with the
    prediction more of them are reconstructed, and none of the blobs it keeps whole or splits
    makes a confirmed wrong point."""
    options = irmocap.SyntheticOptions(drop_probability=0.02, seed=11, partial_occlusion=True)
    folder = simulate.render_walking_session(tmp_path / "occluded", options=options, max_frames=100)
    alone = score_session(folder, volume_options(), predict=False)
    predicted = score_session(folder, volume_options())
    print(f"distinct recall with the body hiding parts of discs: {alone.distinct_recall:.4f} frame by frame, "
          f"{predicted.distinct_recall:.4f} with the prediction")
    # Frame by frame the detector centres most small cut discs itself (CutDiscCentre: 0.859 ->
    # 0.957 here); with the prediction it also centres those it cannot tell the cut side of, on the
    # prediction's side (0.957 -> 0.989; 0.974 when the prediction only kept their centroid). Those
    # no prediction reaches may be one cut disc at their centroid (merged, with the cut's shift as
    # uncertainty), reported (kAmbiguous) of two views: frame by frame 0.957 -> 0.986, with the
    # prediction 0.989 -> 0.991. The other view's epipolar line now places those on their narrow axis
    # (Reconstructor::PlaceCentresOnTheirAxes): frame by frame 0.986 -> 0.9925, with the prediction
    # 0.991 -> 0.9917. So the prediction no longer adds recall here; it must cost little. Why (h15-pred):
    # of the 9 markers found frame by frame and lost with the prediction, 7 are barely cut discs
    # (roundness 0.83-0.86, 90-97 % visible) the prediction recentres on the wrong side (its own error
    # exceeds the centroid's 0.15 px offset), their narrow axis along the epipolar line, so the side is
    # depth: confirmed points 5-6 mm off; 2 are blobs whose one predicted marker did not centre them,
    # which gave no position (now maybe one cut disc as frame by frame: 0.9917 -> 0.9909 here, +76
    # markers on the bench's 2-camera rows). Refusing the prediction's side within one model shift of
    # the centroid wins this take back (0.9933 > 0.9925) but lost 7 / 17 markers on the bench's 2- /
    # 4-camera rows and raised confirmed counts in 22 of its 48 rows: not built (BENCHMARKS.md).
    # A strongly lopsided sliver (roundness 0.5-0.66, kSliverSkewness) is now centred from its shape
    # alone: frame by frame 0.9925 -> 0.9949, with the prediction 0.9917 -> 0.9925 (the gap 6 markers
    # of 2531; leaving a sliver the prediction does not centre maybe one, as before, made it 0.9921).
    assert alone.distinct_recall >= 0.994
    assert predicted.distinct_recall >= 0.992
    assert predicted.distinct_recall >= alone.distinct_recall - 0.003
    assert predicted.confirmed_wrong_splits == 0
    # Nor a marker recentred as one cut disc more than 1 px off (a sliver's: was 1 each way).
    assert predicted.confirmed_wrong_recentred == 0 and alone.confirmed_wrong_recentred == 0
    # Markers one camera lost continue along the other's ray (MARKER_PREDICTED), nearly all of
    # them within 5 mm of the truth; frame by frame there are none.
    print(f"continued along one camera's ray: {predicted.continued}, {predicted.continued_wrong} farther than 5 mm")
    assert predicted.continued > 30 and alone.continued == 0
    assert predicted.continued_wrong <= 0.1 * predicted.continued
    # Confirmed points farther than 5 mm: 0 frame by frame, 6 with the prediction (was 18 -> 32).
    # The 18 were slivers (3-21 % of a disc left) whose centroid, 1-1.5 px off, met the whole view
    # in the other camera: a two-view candidate with a view that narrow is not confirmed now. The
    # 14 more with the prediction were cut discs taken for the one predicted marker at their
    # centroid, 0.3-0.45 px off (5-10 mm in depth): now centred on the prediction's side.
    assert alone.ghosts_unflagged <= 2
    assert predicted.ghosts_unflagged <= alone.ghosts_unflagged + 6
    assert predicted.merged_flagged == predicted.merged_pairs


def test_four_cameras_weigh_a_view_the_body_cuts_little(tmp_path):
    """Issue 15, the issue's conditions with 4 cameras (body occlusion, 2 ms exposure): a limb
    leaves a sliver of a marker's disc in one camera, whose centroid lies up to a pixel off the
    centre; joined to the marker's whole views it pulled the 3D point 5-15 mm away (a miss and a
    confirmed ghost at once). Narrower than its depth predicts from the other views, it now weighs
    little (Reconstructor, width_px): recall 0.948 -> 0.982 and confirmed ghosts 79 -> 4 on these
    80 frames (0.995 with the detector's cut-disc centres too). A split centre the other views disagree with leaves the marker: confirmed points with
    a wrong split among their views 3 -> 0."""
    options = irmocap.SyntheticOptions(drop_probability=0.02, seed=11, partial_occlusion=True, exposure_s=0.002)
    folder = simulate.render_walking_session(tmp_path / "occluded4", num_cameras=4, options=options, max_frames=80)
    s = score_session(folder, volume_options())
    print(f"4 cameras, occlusion and blur: distinct recall {s.distinct_recall:.4f}, confirmed ghosts {s.ghosts_unflagged}, "
          f"confirmed wrong splits {s.confirmed_wrong_splits}")
    assert s.distinct > 1500
    assert s.distinct_recall >= 0.98, f"{s.distinct_found}/{s.distinct}"  # the issue's bound (0.9992 here)
    assert s.ghosts_unflagged <= 20
    assert s.confirmed_wrong_splits == 0


def test_two_cameras_centre_a_small_disc_the_body_cuts(tmp_path):
    """Issue 15, the issue's conditions with the thesis' 2 cameras: a limb cuts a ~1 px disc in
    one camera, its shape looks merged and it was given no position, so with only two cameras the
    marker was lost. Lopsided across its narrow axis (a pair is symmetric), it is now one marker
    centred on its whole disc (BlobDetector, CutDiscCentre): recall 0.902 -> 0.969 on these 80
    frames; with the marker predicted inside a blob barely lopsided, on the prediction's side:
    0.969 -> 0.988. Confirmed points farther than 5 mm 4 -> 16 -> 2 (a sliver's centroid in one
    of the two views is not confirmed); every merged pair is still flagged or split."""
    options = irmocap.SyntheticOptions(drop_probability=0.02, seed=11, partial_occlusion=True, exposure_s=0.002)
    folder = simulate.render_walking_session(tmp_path / "occluded2", options=options, max_frames=80)
    s = score_session(folder, volume_options())
    print(f"2 cameras, occlusion and blur: distinct recall {s.distinct_recall:.4f}, confirmed ghosts {s.ghosts_unflagged}")
    assert s.distinct > 1500
    assert s.distinct_recall >= 0.98, f"{s.distinct_found}/{s.distinct}"
    assert s.ghosts_unflagged <= 6
    assert s.confirmed_wrong_splits == 0 and s.confirmed_wrong_recentred == 0
    assert s.merged_flagged == s.merged_pairs and s.between == 0


@pytest.mark.parametrize("cameras", [2, 4])
def test_the_issues_conditions_with_masked_reflections(cameras, tmp_path):
    """Issue 15's Done-when with everything on at once: the body hiding parts of discs, a 2 ms
    exposure, and static reflections (glints, two other cameras' strobe rings, hot pixels) masked
    by the mask learnt from the same rig's empty volume (irmocap.learn_session_mask): >= 98 % of
    the distinct markers within 5 mm, no confirmed point from a wrong split or a wrong recentred
    centre, and the ghosts the reflections make without the mask are fewer with it."""
    options = irmocap.SyntheticOptions(drop_probability=0.02, seed=11, partial_occlusion=True, exposure_s=0.002,
                                       glints_per_camera=6, strobes_per_camera=2, hot_pixels_per_camera=10)
    rig = simulate.thesis_rig(cameras, target_mm=simulate.walking_target_mm(simulate.walking_scene()))
    folder = simulate.render_walking_session(tmp_path / "walk", rig=rig, options=options, max_frames=60)
    irmocap.render_session(tmp_path / "empty", rig, np.full((40, 1, 3), np.nan), 100.0, options)
    irmocap.learn_session_mask(tmp_path / "empty").rig.save(tmp_path / "masked.toml")
    unmasked = score_session(folder, volume_options())
    masked = score_session(folder, volume_options(), rig=str(tmp_path / "masked.toml"))
    print(f"{cameras} cameras, occlusion, blur, reflections: distinct recall {unmasked.distinct_recall:.4f} unmasked, "
          f"{masked.distinct_recall:.4f} masked; ghosts / confirmed {unmasked.ghosts} / {unmasked.ghosts_unflagged} -> "
          f"{masked.ghosts} / {masked.ghosts_unflagged}")
    assert masked.distinct > 1000
    assert masked.distinct_recall >= 0.98, f"{masked.distinct_found}/{masked.distinct}"
    for s in (unmasked, masked):
        assert s.confirmed_wrong_splits == 0 and s.confirmed_wrong_recentred == 0
    assert masked.ghosts < unmasked.ghosts and masked.ghosts_unflagged <= unmasked.ghosts_unflagged
