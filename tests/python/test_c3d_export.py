"""C3D export of a running session, read back by ezc3d (a reader none of us wrote): the labelled
model markers carry the residual (mm) and the camera mask of the 3D marker each was matched to,
hidden markers and missing joints are invalid samples, joints are computed points (residual 0);
a failed write keeps the frames in memory for another try."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import irmocap
from irmocap import simulate
from test_mocap_session import FRAMES, FPS, actor_session  # noqa: F401  (the rendered actor fixture)
from tiny_disk import export_on_tiny_disk, needs_unshare

ezc3d = pytest.importorskip("ezc3d")


def expected_marker(fc, rig, index: int) -> tuple[np.ndarray, float, int]:
    """Position, residual (mm: reprojection error x depth / focal length, RMS over views), camera mask."""
    reconstruction = fc.reconstruction
    position = reconstruction["positions"][index]
    distances, mask = [], 0
    for camera, _, residual_px in reconstruction["views"][index]:
        cam = rig.cameras[camera]
        depth = (np.asarray(cam.rotation) @ position + np.asarray(cam.translation))[2]
        focal = 0.5 * (cam.model.fx + cam.model.fy)
        distances.append(residual_px * depth / focal)
        mask |= 1 << camera
    return position, float(np.sqrt(np.mean(np.square(distances)))), mask


def run_session(folder: Path, export) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray]:
    """Replays the actor session with `export`; returns the labels and what each frame should hold."""
    positions, residuals, masks = [], [], []
    with irmocap.Session(source=f"replay:{folder / 'rec'}", models=folder / "models.toml",
                         mocap=folder / "actor.mocap") as s:
        s.add_module(export)
        rig = s.rig
        models = irmocap.load_models(folder / "models.toml")
        labels = [f"{m.name}:{name}" for m in models for name in (m.marker_names or
                                                                   [f"M{i + 1}" for i in range(len(m.markers_mm))])]
        labels += list(irmocap.JOINT_NAMES)
        for fc in s:
            p, r, k = [], [], []
            for model in models:
                match = fc.models[model.name]
                for index in match.point_of_marker:
                    if match.found and index >= 0:
                        position, residual, mask = expected_marker(fc, rig, index)
                        p.append(position), r.append(residual), k.append(mask)
                    else:
                        p.append(np.full(3, np.nan)), r.append(-1.0), k.append(0)
            for name in irmocap.JOINT_NAMES:
                joint = fc.skeleton[name]
                p.append(np.full(3, np.nan) if joint is None else joint)
                r.append(-1.0 if joint is None else 0.0)
                k.append(0)
            positions.append(p), residuals.append(r), masks.append(k)
    return labels, np.array(positions), np.array(residuals), np.array(masks)


def test_ezc3d_reads_a_session_with_residuals_and_camera_masks(actor_session, tmp_path):  # noqa: F811
    folder, _, _ = actor_session
    path = tmp_path / "take.c3d"
    export = irmocap.C3dExport(path, rate_hz=FPS)
    labels, positions, residuals, masks = run_session(folder, export)
    assert not path.exists()  # written once, at finish
    export.finish()
    status = export.status
    assert status["written"] and status["frames"] == FRAMES and status["frames_dropped"] == 0, status
    assert status["capacity"] >= FRAMES

    c3d = ezc3d.c3d(str(path))
    point = c3d["parameters"]["POINT"]
    assert [label.strip() for label in point["LABELS"]["value"]] == labels
    assert point["RATE"]["value"][0] == FPS and point["UNITS"]["value"][0].strip() == "mm"
    theirs = np.transpose(c3d["data"]["points"][:3], (2, 1, 0)).astype(float)
    their_residuals = c3d["data"]["meta_points"]["residuals"][0].T
    their_masks = c3d["data"]["meta_points"]["camera_masks"]  # (cameras, points, frames) booleans
    assert theirs.shape == positions.shape

    invalid = residuals < 0
    assert np.all(their_residuals[invalid] < 0)  # flagged as the spec says
    valid = ~invalid
    np.testing.assert_allclose(theirs[valid], positions[valid].astype(np.float32), rtol=0, atol=1e-3)
    measured = valid.copy()
    measured[:, len(labels) - len(irmocap.JOINT_NAMES):] = False
    assert measured.sum() > 0.8 * FRAMES * (len(labels) - 20)  # most model markers were seen
    # Residuals in 0.1 mm steps, never 0 for a measured marker; joints are computed: exactly 0.
    np.testing.assert_allclose(their_residuals[measured], np.maximum(residuals[measured], 0.1), atol=0.051)
    assert np.all(their_residuals[measured] > 0)
    assert np.all(their_residuals[valid & ~measured] == 0)
    assert 0.0 < np.median(residuals[measured]) < 2.0  # mm, from rendered images of 2 cameras at ~3.5 m
    # Camera masks: bit c = camera c saw the marker; both thesis cameras see a reconstructed marker.
    their_bits = np.zeros(masks.shape, dtype=int)
    for camera in range(their_masks.shape[0]):
        their_bits |= their_masks[camera].T.astype(int) << camera
    np.testing.assert_array_equal(their_bits[measured], masks[measured])
    assert np.all(masks[measured] == 0b11)


def test_a_hidden_marker_is_an_invalid_sample(tmp_path):
    """The cap's front-left marker is covered in frames 5-9: the cap is still found from the other
    three, and that marker's samples are invalid (negative residual) for ezc3d."""
    actor = irmocap.SyntheticActor()
    poses = [actor.pose("walking", f / FPS) for f in range(15)]
    positions = np.stack([p["markers_mm"] for p in poses])
    covered = poses[0]["labels"].index("head/front_left")  # the simulator names markers model/marker
    positions[5:10, covered] = np.nan
    irmocap.render_session(tmp_path / "rec", simulate.thesis_rig(2), positions, FPS, marker_names=poses[0]["labels"])
    irmocap.save_models(tmp_path / "models.toml", actor.models())
    actor.config().save(tmp_path / "actor.mocap")
    export = irmocap.C3dExport(tmp_path / "take.c3d", rate_hz=FPS)
    labels, _, residuals, _ = run_session(tmp_path, export)
    export.finish()
    column = labels.index("head:front_left")
    np.testing.assert_array_equal(residuals[:, column] < 0, np.isin(np.arange(15), range(5, 10)))
    c3d = ezc3d.c3d(str(tmp_path / "take.c3d"))
    their_residuals = c3d["data"]["meta_points"]["residuals"][0].T
    assert np.all(their_residuals[5:10, column] < 0) and np.all(their_residuals[:5, column] > 0)
    assert np.all(np.isnan(c3d["data"]["points"][:3, column, 5:10]))  # ezc3d reads invalid samples as NaN


def test_refuses_an_existing_file_and_bad_values(tmp_path):
    (tmp_path / "take.c3d").write_text("x")
    with pytest.raises(irmocap.FileError, match="exists"):
        irmocap.C3dExport(tmp_path / "take.c3d", rate_hz=60.0)
    with pytest.raises(ValueError, match="rate must be positive"):
        irmocap.C3dExport(tmp_path / "new.c3d", rate_hz=0.0)
    with pytest.raises(ValueError, match="does not hold one frame"):
        irmocap.C3dExport(tmp_path / "new.c3d", rate_hz=60.0, memory_budget_bytes=100)
    with pytest.raises(ValueError, match="no frame was collected"):
        irmocap.C3dExport(tmp_path / "new.c3d", rate_hz=60.0).finish()


def test_frames_beyond_the_memory_budget_are_counted(actor_session, tmp_path):  # noqa: F811
    folder, _, _ = actor_session
    export = irmocap.C3dExport(tmp_path / "short.c3d", rate_hz=FPS, memory_budget_bytes=16 * 1024)
    run_session(folder, export)
    status = export.status
    assert 0 < status["capacity"] < FRAMES
    assert status["frames"] == status["capacity"] and status["frames"] + status["frames_dropped"] == FRAMES
    export.finish()
    assert ezc3d.c3d(str(tmp_path / "short.c3d"))["data"]["points"].shape[2] == status["capacity"]


@needs_unshare
def test_a_full_disk_keeps_the_frames_for_another_place(actor_session, tmp_path):  # noqa: F811
    folder, _, _ = actor_session
    result, elsewhere = export_on_tiny_disk("c3d", folder, tmp_path)
    assert result["frames"] == FRAMES
    assert "No space left on device" in result["finish_error"] and "write_to" in result["finish_error"]
    assert result["files"] == []  # no half-written output on the full disk
    assert result["after"]["written"]
    assert ezc3d.c3d(str(elsewhere))["data"]["points"].shape[2] == FRAMES
