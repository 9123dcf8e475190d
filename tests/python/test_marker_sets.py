"""Issue 14, items 1-2: marker sets as data (markerset.toml) and `irmocap teach --markerset` on a
lab's labelled static trial, then `irmocap label` on its trial with what was taught.

The statics and trials are the real ones of ../shared/data/real (Vicon Plug-in-Gait with LPSI/RPSI,
the children's set with one SACR marker, the CMU-style 41 set in a Y-up TRC)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import irmocap
from irmocap import plug_in_gait
from irmocap.cli import main
from irmocap.labelled_trial import read_labelled_trial, static_frame

REAL = Path(__file__).resolve().parents[3] / "shared/data/real"

# static -> (marker set, its trial, the variant the labels choose)
STATICS = {
    "PiG_Calibration-FlatFoot-One.c3d": ("plug-in-gait", "PiG_Motion-FlatFoot-One.c3d", "plug-in-gait"),
    "PiG_Calibration-FlatFoot-Hole.c3d": ("plug-in-gait", "PiG_Motion-FlatFoot-Hole.c3d", "plug-in-gait"),
    "HC033A01.c3d": ("plug-in-gait", "HC033A22.c3d", "plug-in-gait-sacr"),
    "HC038A01.c3d": ("plug-in-gait", "HC038A11.c3d", "plug-in-gait-sacr"),
    "HC039A01.c3d": ("plug-in-gait", "HC039A17.c3d", "plug-in-gait-sacr"),
    "HC040A04.c3d": ("plug-in-gait", "HC040A40.c3d", "plug-in-gait-sacr"),
    "T.trc": ("cmu-41", "ballet_reduced.trc", "cmu-41"),
}


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args], prog_name="irmocap", catch_exceptions=False)


def real(name: str) -> Path:
    path = REAL / name
    if not path.is_file():
        pytest.skip(f"{path} not present")
    return path


@pytest.mark.parametrize("static", sorted(STATICS))
def test_teach_on_every_real_static_then_label_its_trial(static, tmp_path):
    marker_set, trial, variant = STATICS[static]
    models, mocap, out = tmp_path / "models.toml", tmp_path / "subject.mocap", tmp_path / "labelled.c3d"
    taught = run("teach", real(static), "--markerset", marker_set, "--models", models, "--mocap", mocap)
    assert taught.exit_code == 0, taught.output
    assert f"marker set {variant}" in taught.output
    names = [m.name for m in irmocap.load_models(models)]
    assert names == ["head", "chest", "pelvis"]
    config = irmocap.MocapConfig.load(mocap)
    assert (config.chest_model, config.pelvis_model) == ("chest", "pelvis")
    # The CMU files are Y up (MotionBuilder); the labs' C3D files Z up: the static says which.
    assert list(config.world_up) == ([0.0, 1.0, 0.0] if static.endswith(".trc") else [0.0, 0.0, 1.0])
    labelled = run("label", real(trial), "--models", models, "--mocap", mocap, "--out", out)
    assert labelled.exit_code == 0, labelled.output
    fitted = float(labelled.output.split("skeleton fitted")[1].split("%")[0].strip(" │|"))
    # The trials' C3D files also hold Plug-in-Gait's model outputs (joint centres, angles) as
    # points; `label` feeds them all (issue 20 tells them apart). The adults' walk and the ballet
    # hold the torso in every frame.
    if static.startswith("PiG") or static.endswith(".trc"):
        assert fitted >= 99.0, labelled.output
    else:
        assert fitted > 0.0, labelled.output
    assert out.stat().st_size > 0


def test_the_labels_choose_the_plug_in_gait_variant_and_a_missing_marker_is_named():
    pig = irmocap.MarkerSet.builtin("plug-in-gait")
    labels = pig.required_labels()
    assert plug_in_gait.marker_set(labels).name == "plug-in-gait"
    sacr = [label for label in labels if label not in ("LPSI", "RPSI")] + ["SACR"]
    assert plug_in_gait.marker_set(sacr).name == "plug-in-gait-sacr"
    with pytest.raises(ValueError, match=r"plug-in-gait lacks LPSI, RPSI; plug-in-gait-sacr lacks SACR"):
        plug_in_gait.marker_set([label for label in sacr if label != "SACR"])
    assert set(irmocap.builtin_marker_set_names()) == {"plug-in-gait", "plug-in-gait-sacr", "cmu-41", "thesis-suit"}
    assert pig.joints["l_wrist"] == ["LWRA", "LWRB"]
    assert "LHEE" in pig.other_markers()


def test_a_bad_marker_set_file_is_refused_with_its_line(tmp_path):
    text = irmocap.builtin_marker_set_text("plug-in-gait")
    bad = tmp_path / "lab.toml"
    bad.write_text(text.replace('l_knee = "LKNE"', 'l_knee = "LKNEE"'))
    line = next(i for i, row in enumerate(bad.read_text().splitlines(), 1) if "LKNEE" in row)
    with pytest.raises(irmocap.FileError, match=rf"lab.toml:{line}: joints.l_knee: unknown label 'LKNEE'"):
        irmocap.MarkerSet.load(bad)
    result = run("teach", real("PiG_Calibration-FlatFoot-One.c3d"), "--markerset", bad,
                 "--models", tmp_path / "m.toml", "--mocap", tmp_path / "a.mocap")
    assert result.exit_code == 1
    assert f"lab.toml:{line}: joints.l_knee: unknown label 'LKNEE'" in result.output
    assert not (tmp_path / "m.toml").exists()
    result = run("teach", real("HC033A01.c3d"), "--markerset", "cmu-41", "--models", tmp_path / "m.toml",
                 "--mocap", tmp_path / "a.mocap")
    assert result.exit_code == 1 and "cmu-41 lacks" in result.output


def test_a_model_with_fewer_than_3_rigid_markers_is_refused_with_its_line():
    # A lab whose trunk carries a sternum and the two acromia only (Hamner et al. 2010): with the
    # acromia loose the chest has one rigid marker. Said when the file is read, with its line, not
    # when the static is taught (where the message named neither the file nor what to do).
    text = irmocap.builtin_marker_set_text("plug-in-gait").replace(
        'loose = ["LSHO", "RSHO"]', 'loose = ["LSHO", "RSHO", "C7", "T10", "CLAV"]')
    line = next(i for i, row in enumerate(text.splitlines(), 1) if row.startswith("loose = "))
    with pytest.raises(irmocap.FileError, match=rf"lab.toml:{line}: models.chest: 5 of its 7 markers are loose, 2 "
                                                r"rigid; recognition needs at least 3 rigid markers"):
        irmocap.MarkerSet.parse(text, "lab.toml")
    ok = text.replace('loose = ["LSHO", "RSHO", "C7", "T10", "CLAV"]', 'loose = ["LSHO", "RSHO", "C7", "T10"]')
    assert irmocap.MarkerSet.parse(ok, "lab.toml").models[1].loose == ["LSHO", "RSHO", "C7", "T10"]


# A user's anatomical set (ISB-style landmark names) for the same suit, written as a file; the
# Plug-in-Gait trials relabelled into it must be labelled exactly as with the built-in set.
ANATOMICAL = {
    "LFHD": "LFH", "RFHD": "RFH", "LBHD": "LBH", "RBHD": "RBH", "C7": "C7", "T10": "T8", "CLAV": "IJ",
    "STRN": "PX", "RBAK": "RSCAP", "LSHO": "LAC", "RSHO": "RAC", "LASI": "LIAS", "RASI": "RIAS",
    "LPSI": "LIPS", "RPSI": "RIPS", "LELB": "LHLE", "RELB": "RHLE", "LWRA": "LRSP", "LWRB": "LUSP",
    "RWRA": "RRSP", "RWRB": "RUSP", "LFIN": "LHM2", "RFIN": "RHM2", "LTHI": "LTH", "RTHI": "RTH",
    "LKNE": "LFLE", "RKNE": "RFLE", "LTIB": "LSK", "RTIB": "RSK", "LANK": "LFAL", "RANK": "RFAL",
    "LHEE": "LFCC", "RHEE": "RFCC", "LTOE": "LFM2", "RTOE": "RFM2",
}
ANATOMICAL_SET = """format = "irmocap.markerset/1"
name = "anatomical"
description = "ISB landmarks: acromion, iliac spines, epicondyles, styloids, malleoli"
markers = ["LFH", "RFH", "LBH", "RBH", "C7", "T8", "IJ", "PX", "RSCAP", "LAC", "RAC",
           "LIAS", "RIAS", "LIPS", "RIPS", "LHLE", "RHLE", "LRSP", "LUSP", "RRSP", "RUSP", "LHM2", "RHM2",
           "LTH", "RTH", "LFLE", "RFLE", "LSK", "RSK", "LFAL", "RFAL", "LFCC", "RFCC", "LFM2", "RFM2"]

[models.head]
role = "head"
markers = ["LFH", "RFH", "LBH", "RBH"]
origin = ["LFH", "RFH", "LBH", "RBH"]
left = ["LFH", "LBH"]
right = ["RFH", "RBH"]

[models.thorax]
role = "chest"
markers = ["C7", "T8", "IJ", "PX", "RSCAP", "LAC", "RAC"]
origin = "T8"
left = "LAC"
right = "RAC"
loose = ["LAC", "RAC"]

[models.pelvis]
role = "pelvis"
markers = ["LIAS", "RIAS", "LIPS", "RIPS"]
origin = ["LIPS", "RIPS"]
left = "LIAS"
right = "RIAS"

[joints]
l_shoulder = "LAC"
r_shoulder = "RAC"
l_hip = "LIAS"
r_hip = "RIAS"
l_elbow = "LHLE"
r_elbow = "RHLE"
l_wrist = ["LRSP", "LUSP"]
r_wrist = ["RRSP", "RUSP"]
l_knee = "LFLE"
r_knee = "RFLE"
l_ankle = "LFAL"
r_ankle = "RFAL"
l_metatarsal = "LFM2"
r_metatarsal = "RFM2"
"""


def fitted_joints(marker_set, static, trial, labels_of):
    static = dataclasses.replace(static, labels=labels_of(static.labels))
    frame = static_frame(static, marker_set.required_labels())
    taught = irmocap.teach_from_labelled_static(marker_set, static.labels, static.positions_mm[frame])
    fitter = irmocap.SkeletonFitter(taught["models"], taught["config"])
    rng = np.random.default_rng(3)
    out = []
    for points in trial.positions_mm:
        seen = points[np.isfinite(points[:, 0])]
        fit = fitter.fit(seen[rng.permutation(len(seen))])
        out.append([np.nan * np.ones(3) if fit.skeleton[j] is None else np.asarray(fit.skeleton[j])
                    for j in irmocap.JOINT_NAMES])
    return np.asarray(out), taught["models"]


def test_an_anatomical_set_written_as_a_user_would_labels_as_the_built_in_set(tmp_path):
    path = tmp_path / "anatomical.toml"
    path.write_text(ANATOMICAL_SET)
    anatomical = irmocap.MarkerSet.load(path)
    static = read_labelled_trial(real("PiG_Calibration-FlatFoot-One.c3d"))
    trial = read_labelled_trial(real("PiG_Motion-FlatFoot-One.c3d"))
    keep = [i for i, label in enumerate(trial.labels) if label in ANATOMICAL]
    trial.positions_mm = trial.positions_mm[:, keep]  # the markers only (no model outputs)
    same = lambda labels: labels  # noqa: E731
    renamed = lambda labels: [ANATOMICAL.get(label, label + "?") for label in labels]  # noqa: E731
    builtin, builtin_models = fitted_joints(irmocap.MarkerSet.builtin("plug-in-gait"), static, trial, same)
    user, user_models = fitted_joints(anatomical, static, trial, renamed)
    assert [m.name for m in user_models] == ["head", "thorax", "pelvis"]
    np.testing.assert_array_equal(np.isfinite(builtin), np.isfinite(user))
    np.testing.assert_allclose(np.nan_to_num(builtin), np.nan_to_num(user), atol=1e-9)
    assert np.isfinite(builtin).all(axis=2).sum(axis=1).mean() > 18  # and the labelling is a real one


def test_the_readme_example_set_is_a_valid_marker_set():
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    block = readme.split('```toml\nformat = "irmocap.markerset/1"')[1].split("```")[0]
    example = irmocap.MarkerSet.parse('format = "irmocap.markerset/1"' + block, "README.md")
    assert example.name == "anatomical"
    assert example.joints["l_wrist"] == ["LRSP", "LUSP"]
    assert {"LHME", "LFME", "LTAM"} <= set(example.other_markers())


def limb_accuracy(marker_set_name, static_name, trial_name, config_change=None, first_frame=False, cold=False):
    """Clean labelling of a real trial's own markers (shuffled, 0.3 mm noise): the share of seen
    limb joints within 2 mm of their marker (a wrist band: either marker or their centre). `cold`:
    every frame fitted afresh (reset before it), with nothing learned from the frames before."""
    static = read_labelled_trial(real(static_name))
    marker_set = irmocap.MarkerSet.choose(marker_set_name, static.labels)
    required = marker_set.required_labels()
    frame = static_frame(static, required)
    if first_frame:  # no static trial: the motion's first complete frame
        columns = [static.labels.index(label) for label in required]
        frame = int(np.flatnonzero(np.all(np.isfinite(static.positions_mm[:, columns, 0]), axis=1))[0])
    taught = irmocap.teach_from_labelled_static(marker_set, static.labels, static.positions_mm[frame])
    if config_change:
        config_change(taught["config"])
    fitter = irmocap.SkeletonFitter(taught["models"], taught["config"])
    trial = read_labelled_trial(real(trial_name))
    columns = [i for i, label in enumerate(trial.labels) if label in marker_set.markers]
    labels = [trial.labels[i] for i in columns]
    rng = np.random.default_rng(0)
    right = asked = 0
    for points in trial.positions_mm[:, columns]:
        seen = np.isfinite(points[:, 0])
        cloud = points[seen] + rng.normal(0.0, 0.3, (int(seen.sum()), 3))
        if cold:
            fitter.reset()
        skeleton = fitter.fit(cloud[rng.permutation(len(cloud))]).skeleton
        for joint, truth_labels in plug_in_gait.LIMB_TRUTH.items():
            truth = [points[labels.index(m)] for m in truth_labels if np.isfinite(points[labels.index(m), 0])]
            if not truth:
                continue
            if len(truth) == 2:
                truth.append(0.5 * (truth[0] + truth[1]))
            asked += 1
            q = skeleton[joint]
            right += q is not None and min(np.linalg.norm(np.asarray(q) - t) for t in truth) <= 2.0
    return right / asked


def test_the_legs_start_at_the_hip_joint_centres_so_a_crouch_keeps_them():
    # An ice-hockey shot: hip flexion moves the ASIS marker up to 100 mm against the knee, the hip
    # joint centre a few mm. Without the centres the legs' chains break in the crouch.
    with_centres = limb_accuracy("plug-in-gait", "hockey_ti003.c3d", "hockey_ti003.c3d", first_frame=True)

    def markers_only(config):
        config.hip_centres = False
        config.segment_tolerance.hip_knee_mm = 0.0  # the leg accuracy, as before
        config.left.hip_knee_mm = config.right.hip_knee_mm = 0.0  # measured again below

    static = read_labelled_trial(real("hockey_ti003.c3d"))
    columns = [static.labels.index(label) for label in ("LASI", "LKNE", "RASI", "RKNE")]
    first = int(np.flatnonzero(np.all(np.isfinite(static.positions_mm[:, columns, 0]), axis=1))[0])
    p = {label: static.positions_mm[first, static.labels.index(label)] for label in ("LASI", "LKNE", "RASI", "RKNE")}

    def at_the_markers(config):
        markers_only(config)
        config.left.hip_knee_mm = float(np.linalg.norm(p["LASI"] - p["LKNE"]))
        config.right.hip_knee_mm = float(np.linalg.norm(p["RASI"] - p["RKNE"]))

    without = limb_accuracy("plug-in-gait", "hockey_ti003.c3d", "hockey_ti003.c3d", at_the_markers, first_frame=True)
    # Followed frame by frame, the fitter learns how the ASIS-knee distance changes (the legs'
    # learned ranges) and keeps most legs either way (0.96-1.00 without the centres); a frame
    # met afresh has only the static, and there the centres make the difference.
    assert with_centres >= 0.99 and with_centres >= without, (with_centres, without)
    cold_with = limb_accuracy("plug-in-gait", "hockey_ti003.c3d", "hockey_ti003.c3d", first_frame=True, cold=True)
    cold_without = limb_accuracy(
        "plug-in-gait", "hockey_ti003.c3d", "hockey_ti003.c3d", at_the_markers, first_frame=True, cold=True
    )
    assert cold_with >= 0.80 and cold_with >= cold_without + 0.10, (cold_with, cold_without)


def test_a_band_marker_seen_again_far_from_its_prediction_is_taken_back():
    """CMU ballet (the 41-marker set's 127 mm wrist bar), taught from T.trc, fitted frame by frame as
    bench/label_marker_sets.py does: the right bar's followed marker hid with the chain's wrist a
    stand-in; its place, predicted from the seen marker as the forearm turned, drifted 13 mm a frame
    with the forearm's twist, the band's state went on with it, and the marker, seen again 100 mm
    from the prediction, was never taken back (r_wrist right in 0.38 of the frames; 0.77 now)."""
    static = read_labelled_trial(real("T.trc"))
    marker_set = irmocap.MarkerSet.choose("cmu-41", static.labels)
    taught = irmocap.teach_from_labelled_static(
        marker_set, static.labels, static.positions_mm[static_frame(static, marker_set.required_labels())])
    fitter = irmocap.SkeletonFitter(taught["models"], taught["config"])
    trial = read_labelled_trial(real("ballet_reduced.trc"))
    columns = [i for i, label in enumerate(trial.labels) if label in marker_set.markers]
    labels = [trial.labels[i] for i in columns]
    band = [labels.index(m) for m in marker_set.joints["r_wrist"]]
    rng = np.random.default_rng(0)
    right = asked = 0
    for points in trial.positions_mm[:, columns]:
        seen = np.isfinite(points[:, 0])
        cloud = points[seen] + rng.normal(0.0, 0.3, (int(seen.sum()), 3))
        fit = fitter.fit(cloud[rng.permutation(len(cloud))])
        truth = [points[i] for i in band if seen[i]]
        if not truth:
            continue
        if len(truth) == 2:
            truth.append(0.5 * (truth[0] + truth[1]))
        asked += 1
        q = fit.skeleton["r_wrist"]
        right += q is not None and min(np.linalg.norm(np.asarray(q) - t) for t in truth) <= 2.0
    assert asked > 50 and right / asked >= 0.7, (right, asked)


def test_a_set_without_head_markers_labels_the_limbs_as_the_full_set():
    # Many labs put no markers on the head (OpenSim's Rajagopal 2016 set): a set without a head model
    # is taught and fitted; the skeleton has no skullbase and every other joint as with the head.
    import re

    text = (Path(__file__).resolve().parents[2] / "cpp/irmocap/skeleton/markersets/plug-in-gait.toml").read_text()
    head = ("LFHD", "RFHD", "LBHD", "RBHD")
    text = re.sub(r"\[models\.head\].*?(?=\n\[models\.chest\])", "", text, flags=re.S)
    text = text.replace('"LFHD", "RFHD", "LBHD", "RBHD",\n', "").replace('name = "plug-in-gait"', 'name = "no-head"')
    headless = irmocap.MarkerSet.parse(text, "no_head.toml")
    static = read_labelled_trial(real("PiG_Calibration-FlatFoot-One.c3d"))
    trial = read_labelled_trial(real("PiG_Motion-FlatFoot-One.c3d"))
    keep = [i for i, label in enumerate(trial.labels)
            if label in irmocap.MarkerSet.builtin("plug-in-gait").markers and label not in head]
    trial.positions_mm = trial.positions_mm[:, keep]
    trial.labels = [trial.labels[i] for i in keep]
    no_head = lambda labels: labels  # noqa: E731
    full, _ = fitted_joints(irmocap.MarkerSet.builtin("plug-in-gait"), static, trial, no_head)
    headless_joints, models = fitted_joints(headless, static, trial, no_head)
    assert [m.name for m in models] == ["chest", "pelvis"]
    skullbase = irmocap.JOINT_NAMES.index("skullbase")
    assert np.isnan(headless_joints[:, skullbase]).all()
    limbs = [irmocap.JOINT_NAMES.index(j) for j in irmocap.JOINT_NAMES if j.endswith(("elbow", "wrist", "knee", "ankle", "metatarsal"))]
    # Every limb joint the full set places (its head never seen here, its last head standing in),
    # the headless set places too, at the same point.
    np.testing.assert_array_equal(np.isfinite(full[:, limbs]), np.isfinite(headless_joints[:, limbs]))
    np.testing.assert_allclose(np.nan_to_num(full[:, limbs]), np.nan_to_num(headless_joints[:, limbs]), atol=1e-6)
    assert np.isfinite(headless_joints[:, limbs]).all(axis=2).mean() > 0.99


def test_teach_and_label_with_a_set_without_head_markers(tmp_path):
    # From the command line: the summary counts a skeleton complete without the skullbase it can
    # never have, and does not warn.
    import re

    text = (Path(__file__).resolve().parents[2] / "cpp/irmocap/skeleton/markersets/plug-in-gait.toml").read_text()
    text = re.sub(r"\[models\.head\].*?(?=\n\[models\.chest\])", "", text, flags=re.S)
    text = text.replace('"LFHD", "RFHD", "LBHD", "RBHD",\n', "").replace('name = "plug-in-gait"', 'name = "no-head"')
    (tmp_path / "no_head.toml").write_text(text)
    models, mocap = tmp_path / "models.toml", tmp_path / "subject.mocap"
    taught = run("teach", str(real("PiG_Calibration-FlatFoot-One.c3d")), "--markerset", str(tmp_path / "no_head.toml"),
                 "--models", str(models), "--mocap", str(mocap))
    assert taught.exit_code == 0, taught.output
    assert irmocap.MocapConfig.load(mocap).head_model == ""
    labelled = run("label", str(real("PiG_Motion-FlatFoot-One.c3d")), "--models", str(models), "--mocap", str(mocap),
                   "--out", str(tmp_path / "out.trc"))
    assert labelled.exit_code == 0, labelled.output
    assert re.search(r"skeleton complete \(all 19 joints: no skullbase\)\s*│\s*100\.0 %", labelled.output), labelled.output
    assert "skeleton complete in only" not in labelled.output
