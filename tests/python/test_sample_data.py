"""Tests of irmocap.sample_data: the built-in walking trial and the capsule body proxy."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from irmocap.sample_data import (
    CAPSULE_NAMES,
    WalkingTrial,
    body_proxy_capsules,
    capsule_clearance,
    load_walking_trial,
    segment_blocked,
    trial_summary,
)

C3D_PATH = Path(__file__).resolve().parents[3] / "shared/data/real/PiG_Motion-FlatFoot-One.c3d"

EXPECTED_LABELS = (
    "LFHD RFHD LBHD RBHD C7 T10 CLAV STRN RBAK LSHO LELB LWRA LWRB LFIN RSHO RELB RWRA "
    "RWRB RFIN LASI RASI LPSI RPSI LTHI LKNE LTIB LANK LHEE LTOE RTHI RKNE RTIB RANK RHEE RTOE"
).split()

MODEL_OUTPUT = re.compile(r"^(HED|PEL|TRX|[LR](CL|FE|FO|HN|HU|RA|TI|TO))[OALP]$")
MODEL_WORDS = ("Angle", "Power", "Force", "Moment", "GRF", "CentreOfMass")


@pytest.fixture(scope="module")
def trial() -> WalkingTrial:
    return load_walking_trial()


@pytest.fixture(scope="module")
def capsules(trial: WalkingTrial) -> np.ndarray:
    return body_proxy_capsules(trial.positions_mm, trial.labels)


def _index(trial: WalkingTrial) -> dict[str, int]:
    return {label: i for i, label in enumerate(trial.labels)}


def _forward(trial: WalkingTrial, f: int) -> np.ndarray:
    """Horizontal unit vector the subject faces in frame f (PSIS midpoint -> ASIS midpoint)."""
    ix = _index(trial)
    p = trial.positions_mm[f].astype(np.float64)
    v = 0.5 * (p[ix["LASI"]] + p[ix["RASI"]]) - 0.5 * (p[ix["LPSI"]] + p[ix["RPSI"]])
    v[2] = 0.0
    return v / np.linalg.norm(v)


# (a) ---------------------------------------------------------------------------------


def test_npz_loads_with_markers_only(trial: WalkingTrial) -> None:
    assert trial.positions_mm.dtype == np.float32
    assert trial.positions_mm.shape == (255, len(EXPECTED_LABELS), 3)
    assert trial.labels == EXPECTED_LABELS
    assert all(isinstance(label, str) for label in trial.labels)
    assert trial.rate_hz == 100.0
    assert "BTKData" in trial.source and "PiG_Motion-FlatFoot-One.c3d" in trial.source
    for label in trial.labels:
        assert not MODEL_OUTPUT.match(label), label
        assert not any(word in label for word in MODEL_WORDS), label
    # This trial has no invalid samples; none may be all-zero either.
    assert np.isfinite(trial.positions_mm).all()
    assert not np.any(np.all(trial.positions_mm == 0.0, axis=-1))


def test_npz_is_small() -> None:
    from importlib import resources

    size = len(resources.files("irmocap.data").joinpath("walk_markers.npz").read_bytes())
    assert size < 150_000


# (b) ---------------------------------------------------------------------------------


def test_positions_match_c3d(trial: WalkingTrial) -> None:
    ezc3d = pytest.importorskip("ezc3d")
    if not C3D_PATH.is_file():
        pytest.skip(f"{C3D_PATH} not present")
    c3d = ezc3d.c3d(str(C3D_PATH))
    point = c3d["parameters"]["POINT"]
    assert point["UNITS"]["value"][0].strip() == "mm"
    assert float(point["RATE"]["value"][0]) == trial.rate_hz
    c3d_labels = [label.strip() for label in point["LABELS"]["value"]]
    data = c3d["data"]["points"]  # (4, points, frames)
    residuals = c3d["data"]["meta_points"]["residuals"][0]
    assert data.shape[2] == trial.n_frames
    for f in (0, 1, 77, 128, 200, trial.n_frames - 1):
        for m, label in enumerate(trial.labels):
            j = c3d_labels.index(label)
            ours = trial.positions_mm[f, m].astype(np.float64)
            ref = data[:3, j, f]
            if residuals[j, f] < 0 or np.all(ref == 0.0):
                assert np.isnan(ours).all()
            else:
                np.testing.assert_allclose(ours, ref, atol=0.01, rtol=0, err_msg=f"{label} frame {f}")


# (c) ---------------------------------------------------------------------------------


def test_capsule_shape(trial: WalkingTrial, capsules: np.ndarray) -> None:
    assert capsules.shape == (trial.n_frames, len(CAPSULE_NAMES), 7)
    assert capsules.dtype == np.float64
    assert np.isfinite(capsules).all()
    radii = capsules[:, :, 6]
    assert (radii > 0).all()  # no NaN markers in this trial: every capsule is on
    med = dict(zip(CAPSULE_NAMES, np.median(radii, axis=0)))
    assert 50 < med["pelvis"] < 130 and 50 < med["thorax_left"] < 130
    assert 20 < med["thigh_left"] < 80 and 20 < med["shank_right"] < 60
    assert 15 < med["upper_arm_left"] < 55 and 15 < med["forearm_right"] < 45


def test_no_marker_inside_any_capsule(trial: WalkingTrial, capsules: np.ndarray) -> None:
    pos = trial.positions_mm.astype(np.float64)
    # Independent brute-force point-to-segment distance.
    p0 = capsules[:, None, :, 0:3]
    p1 = capsules[:, None, :, 3:6]
    x = pos[:, :, None, :]
    ab = p1 - p0
    t = np.clip(np.sum((x - p0) * ab, -1) / np.maximum(np.sum(ab * ab, -1), 1e-12), 0.0, 1.0)
    dist = np.linalg.norm(x - (p0 + t[..., None] * ab), axis=-1) - capsules[:, None, :, 6]
    assert dist.min() >= 5.0, f"closest marker is {dist.min():.2f} mm from a capsule surface"
    assert capsule_clearance(pos, capsules).min() >= 5.0


def test_nan_marker_switches_capsule_off(trial: WalkingTrial) -> None:
    pos = trial.positions_mm.copy()
    pos[10, trial.labels.index("LKNE")] = np.nan
    caps = body_proxy_capsules(pos, trial.labels)
    k_thigh = CAPSULE_NAMES.index("thigh_left")
    k_shank = CAPSULE_NAMES.index("shank_left")
    assert caps[10, k_thigh, 6] == 0.0 and caps[10, k_shank, 6] == 0.0
    assert caps[11, k_thigh, 6] > 0.0
    assert np.isfinite(caps).all()
    assert capsule_clearance(pos, caps).min() >= 5.0


def test_single_frame(trial: WalkingTrial) -> None:
    caps = body_proxy_capsules(trial.positions_mm[3], trial.labels)
    assert caps.shape == (len(CAPSULE_NAMES), 7)
    assert capsule_clearance(trial.positions_mm[3], caps).min() >= 5.0


# (d) ---------------------------------------------------------------------------------


def _blocked_fraction(trial: WalkingTrial, capsules: np.ndarray, label: str, camera: str) -> float:
    ix = _index(trial)
    pelvis = [ix[m] for m in ("LASI", "RASI", "LPSI", "RPSI")]
    hits = 0
    for f in range(trial.n_frames):
        marker = trial.positions_mm[f, ix[label]].astype(np.float64)
        if camera == "ahead_of_marker":
            cam = marker + 3000.0 * _forward(trial, f)
        else:  # 3 m in front of the pelvis centre, 1.3 m high
            cam = trial.positions_mm[f, pelvis].astype(np.float64).mean(axis=0) + 3000.0 * _forward(trial, f)
            cam[2] = 1300.0
        hits += segment_blocked(cam, marker, capsules[f])
    return hits / trial.n_frames


@pytest.mark.parametrize("camera", ["ahead_of_marker", "ahead_of_pelvis"])
def test_proxy_hides_back_not_front(trial: WalkingTrial, capsules: np.ndarray, camera: str) -> None:
    for label in ("RBAK", "LPSI", "RPSI", "T10"):
        assert _blocked_fraction(trial, capsules, label, camera) > 0.8, label
    for label in ("CLAV", "STRN", "LASI", "RASI", "LFHD", "RFHD", "LKNE", "RKNE"):
        assert _blocked_fraction(trial, capsules, label, camera) < 0.05, label


def test_proxy_hides_front_from_behind(trial: WalkingTrial, capsules: np.ndarray) -> None:
    ix = _index(trial)
    for label in ("CLAV", "STRN", "LASI", "RASI"):
        hits = 0
        for f in range(trial.n_frames):
            marker = trial.positions_mm[f, ix[label]].astype(np.float64)
            hits += segment_blocked(marker - 3000.0 * _forward(trial, f), marker, capsules[f])
        assert hits / trial.n_frames > 0.8, label


def test_segment_blocked_basic() -> None:
    cap = np.array([[0.0, 0.0, 0.0, 0.0, 0.0, 100.0, 20.0]])
    assert segment_blocked(np.array([-100.0, 0.0, 50.0]), np.array([100.0, 0.0, 50.0]), cap)
    assert not segment_blocked(np.array([-100.0, 30.0, 50.0]), np.array([100.0, 30.0, 50.0]), cap)
    assert not segment_blocked(np.array([-100.0, 0.0, 50.0]), np.array([-30.0, 0.0, 50.0]), cap)
    assert segment_blocked(np.array([0.0, 0.0, -100.0]), np.array([0.0, 0.0, 300.0]), cap)  # along axis
    off = cap.copy()
    off[0, 6] = 0.0  # radius 0: ignored
    assert not segment_blocked(np.array([0.0, 0.0, -100.0]), np.array([0.0, 0.0, 300.0]), off)


# summary -----------------------------------------------------------------------------


def test_trial_summary(trial: WalkingTrial) -> None:
    s = trial_summary(trial)
    assert s["n_frames"] == 255 and s["n_markers"] == 35
    np.testing.assert_allclose(np.linalg.norm(s["walking_direction"]), 1.0)
    np.testing.assert_allclose(np.linalg.norm(s["facing_direction"]), 1.0)
    assert s["walking_direction"][0] > 0.99  # walks along +X
    assert s["facing_direction"][0] > 0.95  # faces where it walks
    np.testing.assert_array_equal(s["vertical_axis"], [0.0, 0.0, 1.0])
    assert s["vertical_axis_name"] == "+Z"
    assert s["min_mm"][2] > 0.0 and 1600.0 < s["max_mm"][2] < 1900.0  # floor at Z ~ 0
    assert 2000.0 < s["walking_distance_mm"] < 3500.0
    assert np.all(s["min_mm"] < s["max_mm"])
