"""Python side of the model recognizer and the .mocap actor config (toward issue 3)."""

from __future__ import annotations

import numpy as np
import pytest

import irmocap

CAP = np.array([[0, 0, 0], [70, 10, 0], [-60, 25, 5], [15, 90, 30]], dtype=float)


def test_recognizer_finds_a_cap_among_shuffled_points():
    rng = np.random.default_rng(2)
    angle = 0.7
    rotation = np.array([[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0], [0, 0, 1]])
    cap_world = CAP @ rotation.T + [100.0, 200.0, 1700.0] + rng.normal(0, 0.2, CAP.shape)
    points = np.vstack([rng.uniform(-800, 800, (20, 3)) + [0, 0, 1000], cap_world])
    order = rng.permutation(len(points))
    points = points[order]
    recognizer = irmocap.ModelRecognizer([irmocap.RigidModel("cap", CAP, tolerance_mm=3.0)])
    match = recognizer.recognize(points)["cap"]
    assert match.found and match.num_matched == 4
    expected = [int(np.flatnonzero(order == 20 + k)[0]) for k in range(4)]
    assert list(match.point_of_marker) == expected
    assert np.allclose(match.rotation, rotation, atol=0.01)
    assert np.allclose(match.position_mm, cap_world.mean(axis=0), atol=0.5)
    with pytest.raises(ValueError, match="at least 3"):
        irmocap.RigidModel("two", CAP[:2])


def test_mocap_config_round_trips_and_names_bad_keys(tmp_path):
    config = irmocap.MocapConfig()
    assert config.validate() is None
    config.actor = "ben"
    config.left.elbow_wrist_mm = 231.5
    config.head_rotation_deg = (0.0, 12.0, -3.0)
    config.max_step.wrist_mm = 180.0
    config.save(tmp_path / "ben.mocap")
    back = irmocap.MocapConfig.load(tmp_path / "ben.mocap")
    assert back.to_toml() == config.to_toml()
    assert back.left.elbow_wrist_mm == 231.5 and back.head_rotation_deg == [0.0, 12.0, -3.0]
    assert "distances_mm.left.elbow_wrist" in back.listing()
    (tmp_path / "bad.mocap").write_text('format = "irmocap.mocap/1"\n[distances_mm.right]\nknee_ankle = -4\n')
    with pytest.raises(irmocap.FileError, match=r"distances_mm\.right\.knee_ankle = -4.*must be positive"):
        irmocap.MocapConfig.load(tmp_path / "bad.mocap")
    config.arm_accuracy_mm = 999.0
    assert "tolerance_mm.arm" in config.validate()
    with pytest.raises(ValueError):
        config.save(tmp_path / "never.mocap")
    assert len(irmocap.JOINT_NAMES) == 20 and irmocap.JOINT_NAMES[0] == "skullbase"
