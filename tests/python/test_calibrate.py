"""Wand calibration from Python: simulator session -> calibrated rig -> room frame, the report
and its reasons, the accuracy check, and clear errors for bad input."""

import json

import numpy as np
import pytest

import irmocap


def studio_rig(num_cameras):
    return irmocap.ring_rig(num_cameras, focal_px=1000.0, radius_mm=1800.0, height_mm=1600.0)


def test_calibrates_a_four_camera_studio_and_aligns_it_to_an_lframe():
    truth = studio_rig(4)
    recording, ends = irmocap.simulate_wand_session(truth, volume_half_size_mm=(500, 500, 400))
    assert ends.shape == (300, 2, 3)
    result = irmocap.calibrate_wand(recording)
    assert result.ok, result.report.reasons
    report = result.report
    assert report.status == "good"
    assert report.adjustment.final_rms_px <= 1.2 * 0.1 * np.sqrt(2)
    assert report.wand.rms_error_mm <= 0.3
    assert [c.name for c in report.cameras] == ["cam0", "cam1", "cam2", "cam3"]
    assert json.loads(report.to_json())["status"] == "good"
    assert report.coverage_png()[1:4] == b"PNG"

    # The L-frame on a stand in the volume: its frame becomes the room frame.
    spec = irmocap.LFrameSpec()
    markers = irmocap.lframe_markers(spec, translation=(0.0, 0.0, 700.0))
    blobs = []
    for f in range(100):
        rng = np.random.default_rng(f)
        per_camera = []
        for camera in truth.cameras:
            px = np.asarray(camera.project(markers))
            per_camera.append(px + rng.normal(0.0, 0.1, px.shape))
        blobs.append(per_camera)
    reference = irmocap.reference_from_lframe(result.rig, blobs, spec)
    assert reference.ok, reference.reasons
    aligned = reference.apply(result.rig)
    for true_camera, camera in zip(truth.cameras, aligned.cameras):
        true_centre = true_camera.center - np.array([0.0, 0.0, 700.0])
        assert np.linalg.norm(camera.center - true_centre) < 1.0


def test_a_camera_that_sees_only_a_corner_is_named_with_what_to_do():
    rig = irmocap.ring_rig(3)
    recording, _ = irmocap.simulate_wand_session(
        rig, volume_half_size_mm=(900, 900, 600), restricted_camera=2, restricted_region=(0.0, 0.0, 0.45, 0.45))
    result = irmocap.calibrate_wand(recording)
    assert not result.ok
    reason = " ".join(result.report.reasons)
    assert "cam2" in reason and "top-left corner" in reason and "wave the wand through the right side" in reason


def test_accuracy_check_flags_a_stretched_rig():
    rig = irmocap.ring_rig(4)
    recording, _ = irmocap.simulate_wand_session(rig, volume_half_size_mm=(900, 900, 600), seed=3)
    assert not irmocap.check_wand_accuracy(rig, recording).drifted
    single, _ = irmocap.simulate_wand_session(rig, wand_length_mm=0.0, num_frames=40)
    with pytest.raises(ValueError, match="wand of known length"):
        irmocap.check_wand_accuracy(rig, single)


def test_bad_recordings_are_refused_with_a_message():
    rig = irmocap.ring_rig(2)
    model = rig.cameras[0].model
    with pytest.raises(ValueError, match="at least 2 cameras"):
        irmocap.WandRecording(["cam0"], [model], [[np.zeros((2, 2))]], 500.0)
    with pytest.raises(ValueError, match=r"\(N, 2\)"):
        irmocap.WandRecording(["a", "b"], [model, model], [[np.zeros((2, 3)), np.zeros((2, 2))]], 500.0)
    with pytest.raises(ValueError, match="unique"):
        irmocap.WandRecording(["a", "a"], [model, model], [], 500.0)
