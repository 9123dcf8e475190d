"""Calibration end to end on rendered images: a wand wave and an L-frame rendered by the
simulator, detected, calibrated and aligned; then a further session replayed through the spine
with the calibrated rig must give 3D markers within 0.5 mm RMS of the truth (issue 4)."""

from __future__ import annotations

import numpy as np
import pytest

import irmocap

VOLUME = (900.0, 900.0, 600.0)


@pytest.fixture(scope="module")
def studio(tmp_path_factory):
    """The true rig and the calibrated one, from rendered images only."""
    root = tmp_path_factory.mktemp("calibration")
    truth = irmocap.ring_rig(4)
    options = irmocap.SyntheticOptions()
    _, wand = irmocap.simulate_wand_session(truth, volume_half_size_mm=VOLUME, seed=4)
    irmocap.render_session(root / "wand", truth, wand, 100.0, options)
    spec = irmocap.LFrameSpec(marker_height_mm=7.0)  # 14 mm markers lying on the floor
    lframe = np.repeat(irmocap.lframe_markers(spec)[None], 30, axis=0)
    irmocap.render_session(root / "lframe", truth, lframe, 100.0, options)

    progress = []
    recording = irmocap.read_wand_session(root / "wand", 500.0, progress=lambda done, total: progress.append((done, total)))
    assert progress[-1] == (300, 300)
    result = irmocap.calibrate_wand(recording)
    assert result.ok, result.report.reasons
    _, _, lframe_blobs = irmocap.detect_session_blobs(root / "lframe")
    reference = irmocap.reference_from_lframe(result.rig, lframe_blobs, spec)
    assert reference.ok, reference.reasons
    calibrated = reference.apply(result.rig)
    calibrated.save(root / "calibrated_rig.toml")
    return root, truth, calibrated, result


def test_calibration_from_images_is_at_the_noise_floor(studio):
    _, truth, calibrated, result = studio
    report = result.report
    assert report.status == "good", report.reasons
    # The detector's centroids are far better than the 0.1 px the issue allows for.
    assert report.adjustment.final_rms_px < 0.1
    assert report.wand.rms_error_mm < 0.3
    for true_camera, camera in zip(truth.cameras, calibrated.cameras):
        assert np.linalg.norm(true_camera.center - camera.center) < 1.0


def test_replay_with_the_calibrated_rig_reconstructs_within_half_a_millimetre(studio):
    root, truth, calibrated, _ = studio
    _, markers = irmocap.simulate_wand_session(truth, volume_half_size_mm=VOLUME, num_frames=80, seed=11)
    irmocap.render_session(root / "replay", truth, markers, 100.0, irmocap.SyntheticOptions())
    errors = []
    with irmocap.Session(source=f"replay:{root / 'replay'}", rig=str(root / "calibrated_rig.toml")) as session:
        for fc in session:
            positions = fc.reconstruction["positions"]
            for true_mm in markers[fc.index]:
                if len(positions) == 0:
                    continue
                d = np.linalg.norm(positions - true_mm, axis=1).min()
                if d <= 5.0:
                    errors.append(d)
    assert len(errors) > 0.9 * markers.shape[0] * markers.shape[1]
    rms = float(np.sqrt(np.mean(np.square(errors))))
    print(f"replay with the calibrated rig: {len(errors)} markers, RMS {rms:.3f} mm")
    assert rms <= 0.5
