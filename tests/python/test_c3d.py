"""C3D through irmocap's own reader and writer, checked against ezc3d (a reader none of us wrote)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import irmocap

ezc3d = pytest.importorskip("ezc3d")
REAL = Path(__file__).resolve().parents[3] / "shared/data/real"


def ezc3d_points(path: Path) -> tuple[list[str], np.ndarray, float, str]:
    c3d = ezc3d.c3d(str(path))
    point = c3d["parameters"]["POINT"]
    labels = [label.strip() for label in point["LABELS"]["value"]]
    data = np.transpose(c3d["data"]["points"][:3], (2, 1, 0)).astype(float)
    residuals = c3d["data"]["meta_points"]["residuals"][0].T
    data[(residuals < 0) | np.all(data == 0.0, axis=2)] = np.nan
    return labels, data, float(point["RATE"]["value"][0]), point["UNITS"]["value"][0].strip()


def test_ezc3d_reads_what_we_write(tmp_path) -> None:
    rng = np.random.default_rng(3)
    positions = rng.uniform(-2000, 2000, (50, 12, 3))
    positions[5, 2] = np.nan  # not seen
    labels = [f"LBL{i}" for i in range(12)]
    residuals = rng.uniform(0, 2, (50, 12)).astype(np.float32)
    path = tmp_path / "ours.c3d"
    irmocap.write_c3d(path, labels, positions, 100.0, residuals_mm=residuals)
    their_labels, theirs, rate, units = ezc3d_points(path)
    assert their_labels == labels and rate == 100.0 and units == "mm"
    assert np.isnan(theirs[5, 2]).all()
    valid = ~np.isnan(positions[..., 0])
    np.testing.assert_allclose(theirs[valid], positions[valid].astype(np.float32), rtol=0, atol=1e-3)
    their_residuals = ezc3d.c3d(str(path))["data"]["meta_points"]["residuals"][0].T
    assert their_residuals[5, 2] < 0
    # 0.1 mm steps; a measured residual never rounds to 0 (C3D's value for computed points).
    np.testing.assert_allclose(their_residuals[valid], np.maximum(residuals[valid], 0.1), atol=0.051)
    with pytest.raises(irmocap.FileError, match="exists"):
        irmocap.write_c3d(path, labels, positions, 100.0)


@pytest.mark.parametrize("name", ["PiG_Motion-FlatFoot-One.c3d", "PiG_Calibration-FlatFoot-One.c3d", "shd01.c3d"])
def test_our_reader_agrees_with_ezc3d_on_real_files(name: str) -> None:
    path = REAL / name
    if not path.is_file():
        pytest.skip(f"{path} not present")
    ours = irmocap.read_c3d(path)
    labels, theirs, rate, _ = ezc3d_points(path)
    assert ours["labels"] == labels
    assert ours["rate_hz"] == rate
    assert ours["positions_mm"].shape == theirs.shape
    np.testing.assert_array_equal(np.isnan(ours["positions_mm"]), np.isnan(theirs))
    np.testing.assert_allclose(ours["positions_mm"], theirs, rtol=0, atol=1e-9, equal_nan=True)


OUTPUT_LISTS = {"ANGLES": "angle", "FORCES": "force", "MOMENTS": "moment", "POWERS": "power", "SCALARS": "scalar"}


def test_a_vicon_plug_in_gait_trial_has_its_35_markers_and_158_model_outputs() -> None:
    """PiG_Motion-FlatFoot-One (Vicon) stores 193 points: 35 markers, 80 outputs its POINT:ANGLES,
    FORCES, MOMENTS and POWERS list, and 78 more known by Plug-in-Gait's names (19 segments x 4
    points, the centre of mass and its floor projection)."""
    from irmocap import plug_in_gait
    path = REAL / "PiG_Motion-FlatFoot-One.c3d"
    if not path.is_file():
        pytest.skip(f"{path} not present")
    ours = irmocap.read_c3d(path)
    kinds = dict(zip(ours["labels"], ours["point_kinds"]))
    assert len(kinds) == 193
    assert [label for label, kind in kinds.items() if kind == "marker"] == list(plug_in_gait.MARKERS)
    point = ezc3d.c3d(str(path))["parameters"]["POINT"]
    listed = 0
    for parameter, kind in OUTPUT_LISTS.items():
        for label in point.get(parameter, {}).get("value", []):
            assert kinds[label.strip()] == kind, label
            listed += 1
    assert listed == 80
    assert kinds["CentreOfMass"] == kinds["CentreOfMassFloor"] == "centre of mass"
    assert sum(kind == "segment" for kind in kinds.values()) == 76 and kinds["LFEO"] == "segment"


def test_a_trial_without_output_lists_has_its_outputs_known_by_name() -> None:
    """hockey_ti003 lists no outputs in POINT parameters: Plug-in-Gait's names tell them; the
    stick and puck markers stay markers."""
    path = REAL / "hockey_ti003.c3d"
    if not path.is_file():
        pytest.skip(f"{path} not present")
    ours = irmocap.read_c3d(path)
    markers = [label for label, kind in zip(ours["labels"], ours["point_kinds"]) if kind == "marker"]
    assert len(ours["labels"]) == 124 and len(markers) == 46
    assert "Puck" in markers and "Stick 6" in markers and "LUPA" in markers and "HEDO" not in markers


def test_a_written_c3d_lists_its_angles_in_point_angles(tmp_path) -> None:
    """Outputs named like no Plug-in-Gait output are known only by the file's POINT:ANGLES/FORCES."""
    path = tmp_path / "outputs.c3d"
    labels = ["LASI", "RASI", "knee flexion", "hip flexion", "ground reaction", "LTOE"]
    kinds = ["marker", "marker", "angle", "angle", "force", "marker"]
    irmocap.write_c3d(path, labels, np.ones((3, 6, 3)), 100.0, point_kinds=kinds)
    point = ezc3d.c3d(str(path))["parameters"]["POINT"]
    assert [v.strip() for v in point["ANGLES"]["value"]] == ["knee flexion", "hip flexion"]
    assert [v.strip() for v in point["FORCES"]["value"]] == ["ground reaction"]
    assert [v.strip() for v in point["TYPE_GROUPS"]["value"]] == ["ANGLES", "ANGLE", "FORCES", "FORCE"]
    assert irmocap.read_c3d(path)["point_kinds"] == kinds
    plain = tmp_path / "plain.c3d"
    irmocap.write_c3d(plain, labels, np.ones((3, 6, 3)), 100.0)
    assert irmocap.read_c3d(plain)["point_kinds"] == ["marker"] * 6
    assert "ANGLES" not in ezc3d.c3d(str(plain))["parameters"]["POINT"]
    with pytest.raises(ValueError, match="unknown point kind 'bone'"):
        irmocap.write_c3d(tmp_path / "bad.c3d", labels, np.ones((3, 6, 3)), 100.0, point_kinds=["bone"] * 6)


def test_a_c3d_trial_is_labelled_offline(tmp_path) -> None:
    """Offline labelling through the io reader: unlabeled points in a C3D file in, skeletons out."""
    actor = irmocap.SyntheticActor()
    poses = [actor.pose("walking", f / 100.0) for f in range(30)]
    rng = np.random.default_rng(1)
    order = rng.permutation(len(poses[0]["labels"]))
    points = np.stack([p["markers_mm"][order] for p in poses])
    path = tmp_path / "unlabeled.c3d"
    irmocap.write_c3d(path, [f"U{i}" for i in range(points.shape[1])], points, 100.0)
    trial = irmocap.read_c3d(path)
    fitted = irmocap.SkeletonFitter(actor.models(), actor.config()).fit_trial(trial["positions_mm"])
    wrist = irmocap.JOINT_NAMES.index("l_wrist")
    assert np.all(fitted["status"] == 0)
    assert all(poses[0]["labels"][order[p]] == "l_wrist" for p in fitted["point_of_joint"][:, wrist])


def test_our_reader_reads_residuals_and_camera_masks_ezc3d_wrote(tmp_path) -> None:
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [100]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = ("A", "B")
    c3d["data"]["points"] = np.array([[[1.0], [4.0]], [[2.0], [5.0]], [[3.0], [6.0]], [[1.0], [1.0]]])
    masks = np.zeros((7, 2, 1), bool)
    masks[0, 0, 0] = masks[2, 0, 0] = True
    c3d["data"]["meta_points"] = {"residuals": np.array([[[3.0], [-1.0]]]), "camera_masks": masks}
    path = tmp_path / "theirs.c3d"
    c3d.write(str(path))
    ours = irmocap.read_c3d(path)
    assert ours["labels"] == ["A", "B"]
    assert ours["residuals_mm"][0, 0] == pytest.approx(3.0) and ours["camera_masks"][0, 0] == 0b101
    assert np.isnan(ours["positions_mm"][0, 1]).all() and ours["residuals_mm"][0, 1] == -1
    np.testing.assert_array_equal(ours["positions_mm"][0, 0], [1.0, 2.0, 3.0])
