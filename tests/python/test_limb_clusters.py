"""Issue 14: joints as points of limb clusters (markerset.toml `role = "segment"` models, joints
`{ cluster = ..., at = [...] }`), as another lab's cluster set has them (Hamner et al. 2010: thigh
and shank plates of three markers, the knee and ankle markers in the static only).

The trial is built from a real one (the Plug-in-Gait walk of ../shared/data/real): three virtual
markers are put rigidly on each thigh and shank, the knee and ankle markers are kept in the static
only, and the labelling must put the knees and ankles where the removed markers were."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import irmocap
from irmocap.cli import main
from irmocap.labelled_trial import read_labelled_trial, static_frame

REAL = Path(__file__).resolve().parents[3] / "shared/data/real"

# Per cluster: three markers in the segment's frame (X from its lower joint marker towards its upper
# one, the XY plane through the pelvis' left-right axis), mm. Each plate its own shape, as a lab's
# hand-placed plates are, and on the leg's outside (+Y on the left leg, -Y on the right).
PLATES = {
    "LTH": ((150.0, 70.0, 15.0), (240.0, 62.0, 75.0), (205.0, 78.0, -55.0)),
    "RTH": ((140.0, -72.0, 20.0), (255.0, -60.0, 65.0), (190.0, -80.0, -70.0)),
    "LSH": ((120.0, 66.0, 45.0), (215.0, 60.0, -20.0), (160.0, 74.0, -85.0)),
    "RSH": ((110.0, -62.0, 40.0), (230.0, -68.0, -30.0), (175.0, -76.0, -75.0)),
}
# Each plate's segment: its lower and upper joint markers.
SEGMENTS = {"LTH": ("LKNE", "LASI"), "RTH": ("RKNE", "RASI"), "LSH": ("LANK", "LKNE"), "RSH": ("RANK", "RKNE")}
CALIBRATION = ("LKNE", "RKNE", "LANK", "RANK")  # in the static only


def real(name: str) -> Path:
    path = REAL / name
    if not path.is_file():
        pytest.skip(f"{path} not present")
    return path


def cluster_set_text() -> str:
    """The built-in Plug-in-Gait set with the plates as limb clusters: the knees and ankles points
    of them (`at` the static's knee and ankle markers), THI and TIB extras as before."""
    text = irmocap.builtin_marker_set_text("plug-in-gait")
    labels = [f"{plate}{k}" for plate in PLATES for k in (1, 2, 3)]
    text = text.replace("markers = [\n", "markers = [\n  " + ", ".join(f'"{label}"' for label in labels) + ",\n", 1)
    models = "".join(f'[models.{plate.lower()}]\nrole = "segment"\nmarkers = ["{plate}1", "{plate}2", "{plate}3"]\n\n'
                     for plate in PLATES)
    text = text.replace("[joints]\n", models + "[joints]\n")
    for joint, plate, marker in (("l_knee", "LTH", "LKNE"), ("r_knee", "RTH", "RKNE"),
                                 ("l_ankle", "LSH", "LANK"), ("r_ankle", "RSH", "RANK")):
        old = f'{joint} = "{marker}"'
        assert old in text
        text = text.replace(old, f'{joint} = {{ cluster = "{plate.lower()}", at = "{marker}" }}')
    return text


def with_plates(trial, keep_calibration: bool):
    """The trial's markers (no model outputs) with the plates' markers added, rigid on their segment
    frame by frame; without the knee and ankle markers unless `keep_calibration`. Also returns
    those markers' positions (the truth), per label."""
    marker_set = irmocap.MarkerSet.builtin("plug-in-gait")
    columns = [i for i, label in enumerate(trial.labels) if label in marker_set.markers]
    labels = [trial.labels[i] for i in columns]
    P = trial.positions_mm[:, columns]
    at = {label: P[:, labels.index(label)] for label in labels}
    left = at["LASI"] - at["RASI"]
    added = []
    for plate, shape in PLATES.items():
        lower, upper = at[SEGMENTS[plate][0]], at[SEGMENTS[plate][1]]
        x = upper - lower
        x /= np.linalg.norm(x, axis=1, keepdims=True)
        y = left - x * np.sum(left * x, axis=1, keepdims=True)
        y /= np.linalg.norm(y, axis=1, keepdims=True)
        z = np.cross(x, y)
        for local in shape:
            added.append(lower + local[0] * x + local[1] * y + local[2] * z)  # NaN where a marker was hidden
    out_labels = labels + [f"{plate}{k}" for plate in PLATES for k in (1, 2, 3)]
    out = np.concatenate([P, np.stack(added, axis=1)], axis=1)
    removed = {label: out[:, out_labels.index(label)] for label in CALIBRATION}
    if not keep_calibration:
        keep = [i for i, label in enumerate(out_labels) if label not in CALIBRATION]
        return dataclasses.replace(trial, labels=[out_labels[i] for i in keep], positions_mm=out[:, keep]), removed
    return dataclasses.replace(trial, labels=out_labels, positions_mm=out), removed


def test_the_clusters_put_the_knees_and_ankles_where_their_removed_markers_were(tmp_path):
    path = tmp_path / "clusters.toml"
    path.write_text(cluster_set_text())
    marker_set = irmocap.MarkerSet.load(path)
    assert marker_set.joint_clusters == {"l_knee": "lth", "r_knee": "rth", "l_ankle": "lsh", "r_ankle": "rsh"}
    static, _ = with_plates(read_labelled_trial(real("PiG_Calibration-FlatFoot-One.c3d")), keep_calibration=True)
    taught = irmocap.teach_from_labelled_static(marker_set, static.labels,
                                                static.positions_mm[static_frame(static, marker_set.required_labels())])
    assert sorted(m.joint for m in taught["config"].limb_models) == ["l_ankle", "l_knee", "r_ankle", "r_knee"]
    motion, truth = with_plates(read_labelled_trial(real("PiG_Motion-FlatFoot-One.c3d")), keep_calibration=False)
    assert not set(CALIBRATION) & set(motion.labels)
    truth_of = {joint: truth[marker] for joint, marker in
                (("l_knee", "LKNE"), ("r_knee", "RKNE"), ("l_ankle", "LANK"), ("r_ankle", "RANK"))}
    fitter = irmocap.SkeletonFitter(taught["models"], taught["config"])
    rng = np.random.default_rng(1)
    right = {joint: 0 for joint in truth_of}
    asked = {joint: 0 for joint in truth_of}
    for f, points in enumerate(motion.positions_mm):
        seen = points[np.isfinite(points[:, 0])]
        cloud = seen + rng.normal(0.0, 0.3, seen.shape)
        skeleton = fitter.fit(cloud[rng.permutation(len(cloud))]).skeleton
        for joint, true_mm in truth_of.items():
            if not np.isfinite(true_mm[f, 0]):
                continue
            asked[joint] += 1
            q = skeleton[joint]
            right[joint] += q is not None and np.linalg.norm(np.asarray(q) - true_mm[f]) <= 3.0
    assert min(asked.values()) > 100
    for joint in truth_of:
        assert right[joint] >= 0.97 * asked[joint], (joint, right[joint], asked[joint])


def test_an_isosceles_plate_is_not_taken_turned_over(tmp_path, monkeypatch):
    # The right shank's plate an isosceles triangle (two markers mirrored across the third's line):
    # its points fit it turned over as well, the ankle then on the other side of the plate's axis,
    # 150 mm off. The ankle must lie a shank's length from the knee the thigh's cluster gives.
    monkeypatch.setitem(PLATES, "RSH", ((150.0, -70.0, 40.0), (150.0, -70.0, -40.0), (230.0, -66.0, 0.0)))
    path = tmp_path / "clusters.toml"
    path.write_text(cluster_set_text())
    marker_set = irmocap.MarkerSet.load(path)
    static, _ = with_plates(read_labelled_trial(real("PiG_Calibration-FlatFoot-One.c3d")), keep_calibration=True)
    taught = irmocap.teach_from_labelled_static(marker_set, static.labels,
                                                static.positions_mm[static_frame(static, marker_set.required_labels())])
    motion, truth = with_plates(read_labelled_trial(real("PiG_Motion-FlatFoot-One.c3d")), keep_calibration=False)
    fitter = irmocap.SkeletonFitter(taught["models"], taught["config"])
    right = asked = 0
    for seed in range(3):
        rng = np.random.default_rng(seed)
        fitter.reset()
        for f, points in enumerate(motion.positions_mm):
            seen = points[np.isfinite(points[:, 0])]
            cloud = seen + rng.normal(0.0, 0.3, seen.shape)
            q = fitter.fit(cloud[rng.permutation(len(cloud))]).skeleton["r_ankle"]
            if not np.isfinite(truth["RANK"][f, 0]):
                continue
            asked += 1
            right += q is not None and np.linalg.norm(np.asarray(q) - truth["RANK"][f]) <= 3.0
    assert asked > 300 and right >= 0.97 * asked, (right, asked)


def test_teach_writes_the_clusters_and_the_limb_models_from_the_command_line(tmp_path):
    # `irmocap teach static --markerset FILE`: the clusters' models and the .mocap's [[limb_model]].
    path = tmp_path / "clusters.toml"
    path.write_text(cluster_set_text())
    static, _ = with_plates(read_labelled_trial(real("PiG_Calibration-FlatFoot-One.c3d")), keep_calibration=True)
    trc = tmp_path / "static.trc"
    irmocap.write_trc(trc, static.labels, static.positions_mm, 100.0)
    models, mocap = tmp_path / "models.toml", tmp_path / "subject.mocap"
    result = CliRunner().invoke(main, ["teach", str(trc), "--markerset", str(path), "--models", str(models),
                                       "--mocap", str(mocap)], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    assert "joints given by limb clusters" in result.output
    assert [m.name for m in irmocap.load_models(models)] == ["head", "chest", "pelvis", "lth", "rth", "lsh", "rsh"]
    assert {(m.joint, m.model) for m in irmocap.MocapConfig.load(mocap).limb_models} == {
        ("l_knee", "lth"), ("r_knee", "rth"), ("l_ankle", "lsh"), ("r_ankle", "rsh")}
    assert "[[limb_model]]" in mocap.read_text()


def test_a_joint_naming_an_unknown_cluster_is_refused_with_its_line():
    text = cluster_set_text().replace('cluster = "lth"', 'cluster = "l_thigh"')
    line = next(i for i, row in enumerate(text.splitlines(), 1) if 'cluster = "l_thigh"' in row)
    with pytest.raises(irmocap.FileError, match=rf"lab.toml:{line}: joints.l_knee.cluster = \"l_thigh\": no model of "
                                                r"that name; the set's limb clusters \(role = \"segment\"\) are 'lth'"):
        irmocap.MarkerSet.parse(text, "lab.toml")


def test_a_range_of_motion_of_a_cluster_set_needs_no_calibration_markers():
    # A lab's motion trials carry the plates, not the static's knee and ankle markers: a range of
    # motion of such a set is learned without them. The segments ending at a cluster's joint keep
    # the static's (the clusters' poses place those joints); the foot's, from the ankle the shank
    # cluster places to the toe marker, is learned (the fitter searches its shell).
    marker_set = irmocap.MarkerSet.parse(cluster_set_text(), "clusters.toml")
    static, _ = with_plates(read_labelled_trial(real("PiG_Calibration-FlatFoot-One.c3d")), keep_calibration=True)
    taught = irmocap.teach_from_labelled_static(marker_set, static.labels,
                                                static.positions_mm[static_frame(static, marker_set.required_labels())])
    motion, _ = with_plates(read_labelled_trial(real("PiG_Motion-FlatFoot-Hole.c3d")), keep_calibration=False)
    learned = irmocap.learn_from_range_of_motion(marker_set, taught, motion.labels, motion.positions_mm)
    notes = [note for note in learned["notes"] if note.startswith("range of motion")]
    assert any("left elbow-wrist" in note for note in notes)
    assert not any(word in note for note in notes for word in ("hip-knee", "knee-ankle"))
    assert any(note.startswith("range of motion: left ankle-foot") and " frames" in note for note in notes)
    before, after = taught["config"], learned["config"]
    assert (after.left.knee_ankle_mm, after.segment_tolerance.knee_ankle_mm) == \
        (before.left.knee_ankle_mm, before.segment_tolerance.knee_ankle_mm)
    # A set's model marker missing from the trial is still refused, naming it.
    without = [i for i, label in enumerate(motion.labels) if label != "LTH2"]
    with pytest.raises(ValueError, match="lacks plug-in-gait markers LTH2"):
        irmocap.learn_from_range_of_motion(marker_set, taught, [motion.labels[i] for i in without],
                                           motion.positions_mm[:, without])
