"""Issue 3's real-data targets: the BTKData Plug-in-Gait walking trial, labels stripped and shuffled.

Models and distances are taught from the static calibration trial of the same subject, never from
the motion trial. Markers are read with ezc3d (a reader none of us wrote).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import irmocap
from irmocap import evaluation, plug_in_gait

REAL = Path(__file__).resolve().parents[3] / "shared/data/real"
ezc3d = pytest.importorskip("ezc3d")


def read_c3d(name: str) -> tuple[list[str], np.ndarray, dict[str, np.ndarray]]:
    """(labels of the 35 markers, (F, 35, 3) mm with NaN for invalid samples, {label: (F, 3)} of all points)."""
    path = REAL / name
    if not path.is_file():
        pytest.skip(f"{path} not present")
    c3d = ezc3d.c3d(str(path))
    point = c3d["parameters"]["POINT"]
    assert point["UNITS"]["value"][0].strip() == "mm"
    labels = [label.strip() for label in point["LABELS"]["value"]]
    data = np.transpose(c3d["data"]["points"][:3], (2, 1, 0)).astype(float)
    residuals = c3d["data"]["meta_points"]["residuals"][0].T
    data[(residuals < 0) | np.all(data == 0.0, axis=2)] = np.nan
    rows = [labels.index(m) for m in plug_in_gait.MARKERS]
    everything = {label: data[:, i] for i, label in enumerate(labels)}
    return list(plug_in_gait.MARKERS), data[:, rows], everything


@pytest.fixture(scope="module")
def subject():
    labels, static, _ = read_c3d("PiG_Calibration-FlatFoot-One.c3d")
    models, config = plug_in_gait.teach_from_static(labels, static[0], actor="ANTO_M")
    return models, config


@pytest.fixture(scope="module")
def walk():
    labels, points, everything = read_c3d("PiG_Motion-FlatFoot-One.c3d")
    centres = {joint: everything[label] for joint, label in plug_in_gait.JOINT_CENTRES.items() if label in everything}
    return labels, points, centres


def run(subject, walk, seed: int, hide: float, ghosts: int) -> evaluation.LabellingReport:
    models, config = subject
    labels, points, centres = walk
    frames, source = evaluation.corrupt_trial(
        points, np.random.default_rng(seed), noise_mm=0.3, hide_fraction=hide, ghosts_per_frame=ghosts
    )
    fitter = irmocap.SkeletonFitter(models, config)
    return evaluation.evaluate_labelling(
        fitter, frames, source, labels, points, plug_in_gait.LIMB_TRUTH, joint_centres_mm=centres
    )


def test_teaching_from_the_static_trial_gives_a_valid_actor(subject) -> None:
    models, config = subject
    assert [m.name for m in models] == ["head", "chest", "pelvis"]
    assert config.validate() is None
    assert (config.chest_model, config.pelvis_model) == ("chest", "pelvis")
    # The pelvis' four markers are nearly a symmetric trapezoid: the teaching check says so.
    assert any("symmetric" in problem for problem in irmocap.check_distinct(models[2]))
    assert not irmocap.check_distinct(models[0], models[1:])


@pytest.mark.parametrize("seed", [1, 2])
def test_shuffled_noisy_walk_is_labelled(subject, walk, seed: int) -> None:
    report = run(subject, walk, seed, hide=0.0, ghosts=0)
    print(report.summary())
    assert report.right_fraction >= 0.995, report.summary()
    for model in ("head", "chest", "pelvis"):
        assert report.models_found[model] >= 0.995, report.summary()
    assert report.fitted_fraction == 1.0
    assert not report.jumps, report.jumps
    # Joints sit on their markers (the thesis' joints are marker positions, SYSTEM.md §4).
    assert max(report.error_to_marker_mm.values()) < 1.0, report.error_to_marker_mm


@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5, 6])
def test_hidden_markers_and_ghosts(subject, walk, seed: int) -> None:
    report = run(subject, walk, seed, hide=0.10, ghosts=5)
    print(report.summary())
    assert report.right_fraction >= 0.97, report.summary()
    assert not report.jumps, report.jumps


def test_the_evaluation_counts_wrong_labels(subject, walk) -> None:
    """The score must be able to fail: a fitter with swapped left/right distances and wide shells
    that ignores continuity gets the arms and legs of the walk wrong."""
    models, config = subject
    bad = irmocap.MocapConfig()
    bad.chest_model, bad.pelvis_model = "chest", "pelvis"
    bad.left_shoulder_marker, bad.right_shoulder_marker = "RSHO", "LSHO"  # arms searched from the wrong side
    bad.left_hip_marker, bad.right_hip_marker = "LASI", "RASI"
    bad.left, bad.right = config.left, config.right
    bad.arm_accuracy_mm = bad.leg_accuracy_mm = 60.0
    bad.ik_enabled = False
    labels, points, _ = walk
    frames, source = evaluation.corrupt_trial(points, np.random.default_rng(1))
    report = evaluation.evaluate_labelling(
        irmocap.SkeletonFitter(models, bad), frames, source, labels, points, plug_in_gait.LIMB_TRUTH
    )
    assert report.right_by_joint["l_elbow"] < 0.5
    assert report.right_fraction < 0.9
