"""Bindings contract: cameras and rigs, the detector and the reconstructor from Python, stubs."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

import irmocap
from irmocap import _core, simulate


def test_rig_round_trip_and_lookup(tmp_path):
    rig = simulate.thesis_rig(3)
    rig.save(tmp_path / "rig.toml")
    back = irmocap.Rig.load(tmp_path / "rig.toml")
    assert back.names == ["cam0", "cam1", "cam2"]
    assert np.array_equal(back["cam1"].rotation, rig[1].rotation)
    assert np.array_equal(back[2].translation, rig[2].translation)
    with pytest.raises(KeyError):
        back["nope"]
    with pytest.raises(irmocap.FileError, match="file not found"):
        irmocap.Rig.load(tmp_path / "absent.toml")


def test_camera_projection_matches_the_opencv_model():
    model = irmocap.CameraModel(640, 480, 600.0, 610.0, 320.0, 240.0, [-0.2, 0.05, 0.001, -0.002, 0.01])
    points = np.array([[100.0, -50.0, 2000.0], [-300.0, 200.0, 3000.0]])
    x, y = points[:, 0] / points[:, 2], points[:, 1] / points[:, 2]
    k1, k2, p1, p2, k3 = model.distortion
    r2 = x * x + y * y
    radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    expected = np.stack([600.0 * xd + 320.0, 610.0 * yd + 240.0], axis=1)
    assert np.allclose(model.project(points), expected, atol=1e-9)
    ideal = model.undistort_pixels(expected)
    assert np.allclose(ideal, np.stack([600.0 * x + 320.0, 610.0 * y + 240.0], axis=1), atol=1e-6)


def test_detector_and_reconstructor_from_python_match_the_truth():
    rig = simulate.thesis_rig(2)
    rng = np.random.default_rng(4)
    markers = rng.uniform([-600, -600, 400], [600, 600, 1600], size=(12, 3))
    images, truth = irmocap.render_frame(rig, markers)
    assert images[0].shape == (480, 640)
    detector = irmocap.BlobDetector()
    points = []
    for c in range(2):
        blobs = detector.detect(images[c], rig[c].model)
        assert blobs["pixel"].shape[1] == 2
        points.append(blobs["undistorted"][~blobs["merged"]])
    result = irmocap.Reconstructor(rig).reconstruct(points)
    found = 0
    for m in markers:
        d = np.linalg.norm(result["positions"] - m, axis=1)
        found += d.min() < 2.0
    assert found >= 11
    position, error = irmocap.triangulate(rig, [0, 1], np.array([rig[0].project(markers[:1])[0], rig[1].project(markers[:1])[0]]))
    assert np.linalg.norm(position - markers[0]) < 1e-6 and error < 1e-6


def test_bad_arrays_give_value_errors():
    rig = simulate.thesis_rig(2)
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        rig[0].project(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="storage must be"):
        irmocap.render_session("/tmp/x", rig, np.zeros((1, 1, 3)), 100.0, storage="avi")
    with pytest.raises(ValueError, match="positions_mm"):
        irmocap.render_session("/tmp/x", rig, np.zeros((1, 3)), 100.0)


def test_stub_file_lists_every_public_name_of_the_extension():
    stub = Path(irmocap.__file__).with_name("_core.pyi")
    assert stub.exists(), "irmocap/_core.pyi must ship with the package"
    tree = ast.parse(stub.read_text())
    declared = set()
    for node in tree.body:
        if isinstance(node, (ast.ClassDef, ast.FunctionDef)):
            declared.add(node.name)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            declared.add(node.target.id)
        elif isinstance(node, ast.Assign):
            declared.update(t.id for t in node.targets if isinstance(t, ast.Name))
    public = {name for name in dir(_core) if not name.startswith("_")}
    assert public - declared == set(), "add these to python/irmocap/_core.pyi"
    assert declared - public - {"__version__", "__all__"} == set(), "the stub declares names the extension lacks"
    # Every method of every class is declared too.
    classes = {n.name: n for n in tree.body if isinstance(n, ast.ClassDef)}
    for name, node in classes.items():
        members = {b.name for b in node.body if isinstance(b, ast.FunctionDef)} | {
            b.target.id for b in node.body if isinstance(b, ast.AnnAssign) and isinstance(b.target, ast.Name)
        }
        actual = {m for m in vars(getattr(_core, name)) if not m.startswith("_")}
        assert actual - members == set(), f"{name}: add {sorted(actual - members)} to the stub"
