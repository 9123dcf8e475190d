"""Issue 14, items 2-3: a subject's ranges learned from a labelled range-of-motion trial
(`irmocap teach STATIC --markerset ... --rom TRIAL`, `irmocap.learn_from_range_of_motion`).

Real data of ../shared/data/real: a child's static (HC033A01) and two of its walks (HC033A10 as the
range of motion, HC033A22 to label). The child's knee marker slides: its distance to the ankle
marker is 384 mm in the static and 351-388 mm while walking, beyond the static's default shell
(+-25 mm); the learned shell holds every frame of the trial it was learned from."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import irmocap
from irmocap import plug_in_gait
from irmocap.cli import main
from irmocap.labelled_trial import read_labelled_trial, static_frame
from shared_eval import eval_modules

REPO = Path(__file__).resolve().parents[2]
REAL = REPO.parent / "shared/data/real"


def real(name: str) -> Path:
    path = REAL / name
    if not path.is_file():
        pytest.skip(f"{path} not present")
    return path


def taught_from(static_name: str):
    static = read_labelled_trial(real(static_name))
    marker_set = plug_in_gait.marker_set(static.labels)
    frame = static_frame(static, marker_set.required_labels())
    return marker_set, irmocap.teach_from_labelled_static(marker_set, static.labels, static.positions_mm[frame])


def knee_ankle_mm(trial, side: str) -> np.ndarray:
    knee, ankle = trial.labels.index(side + "KNE"), trial.labels.index(side + "ANK")
    d = np.linalg.norm(trial.positions_mm[:, knee] - trial.positions_mm[:, ankle], axis=1)
    return d[np.isfinite(d)]


def test_the_learned_shell_holds_every_frame_of_the_range_of_motion():
    marker_set, taught = taught_from("HC033A01.c3d")
    rom = read_labelled_trial(real("HC033A10.c3d"))
    learned = irmocap.learn_from_range_of_motion(marker_set, taught, rom.labels, rom.positions_mm, coverage=1.0)
    before, after = taught["config"], learned["config"]
    tolerance = after.segment_tolerance.knee_ankle_mm
    for side, limbs_before, limbs_after in (("L", before.left, after.left), ("R", before.right, after.right)):
        d = knee_ankle_mm(rom, side)
        # The static's shell misses the walk's bent knee ...
        assert d.min() < limbs_before.knee_ankle_mm - 25.0
        # ... the learned one holds every frame, and still the static's own distance.
        assert np.all(np.abs(d - limbs_after.knee_ankle_mm) <= tolerance)
        assert abs(limbs_before.knee_ankle_mm - limbs_after.knee_ankle_mm) <= tolerance - 25.0 + 1e-6
    # Ranges the static's defaults already hold are left as they are: never a narrower shell.
    assert after.segment_tolerance.elbow_wrist_mm == before.segment_tolerance.elbow_wrist_mm
    assert after.left.elbow_wrist_mm == before.left.elbow_wrist_mm
    assert any("knee-ankle" in note and "+-" in note for note in learned["notes"])
    # The models: skin drift and loose slack never below the static's defaults.
    for m_before, m_after in zip(taught["models"], learned["models"]):
        assert m_after.tolerance_mm == m_before.tolerance_mm
        assert m_after.skin_drift_mm >= m_before.skin_drift_mm
        assert all(a >= b for a, b in zip(m_after.marker_slack_mm, m_before.marker_slack_mm))


def test_teach_with_a_range_of_motion_then_label_another_trial(tmp_path):
    models, mocap = tmp_path / "models.toml", tmp_path / "subject.mocap"
    result = CliRunner().invoke(main, ["teach", str(real("HC033A01.c3d")), "--markerset", "plug-in-gait", "--rom",
                                       str(real("HC033A10.c3d")), "--models", str(models), "--mocap", str(mocap)],
                                prog_name="irmocap", catch_exceptions=False)
    assert result.exit_code == 0, result.output
    assert "range of motion: left knee-ankle" in result.output
    config = irmocap.MocapConfig.load(mocap)
    assert config.segment_tolerance.knee_ankle_mm > 25.0
    # The acceptance measure's protocol (../shared/eval) on the child's other walk, with what was taught.
    _, labelling, mocapdata = eval_modules()

    pts, labels, _ = mocapdata.load(str(real("HC033A22.c3d")))
    fitter_models = irmocap.load_models(models)

    def score(seed, hide, ghosts):
        fitter = irmocap.SkeletonFitter(fitter_models, config)

        def fit_frame(points):
            skeleton = fitter.fit(points).skeleton
            return {j: (None if skeleton[j] is None else np.asarray(skeleton[j])) for j in labelling.JOINT_TRUTH}

        return labelling.score(pts, labels, fit_frame, np.random.default_rng(seed), hide=hide, ghosts=ghosts)

    clean, hidden = score(0, 0.0, 0), score(0, 0.10, 5)
    assert clean["limb_accuracy"] >= 0.995 and clean["jumps"] == 0
    assert hidden["limb_accuracy"] >= 0.97 and hidden["jumps"] == 0


def test_a_range_of_motion_without_the_sets_markers_or_frames_is_refused(tmp_path):
    marker_set, taught = taught_from("HC033A01.c3d")
    rom = read_labelled_trial(real("HC033A10.c3d"))
    without = [i for i, label in enumerate(rom.labels) if label != "LKNE"]
    with pytest.raises(ValueError, match="lacks plug-in-gait-sacr markers LKNE"):
        irmocap.learn_from_range_of_motion(marker_set, taught, [rom.labels[i] for i in without],
                                           rom.positions_mm[:, without])
    with pytest.raises(ValueError, match="has 5 frames; it needs at least 20"):
        irmocap.learn_from_range_of_motion(marker_set, taught, rom.labels, rom.positions_mm[:5])
    with pytest.raises(ValueError, match=r"\(F, N, 3\)"):
        irmocap.learn_from_range_of_motion(marker_set, taught, rom.labels, rom.positions_mm[0])
    run = CliRunner().invoke(main, ["teach", str(real("HC033A01.c3d")), "--rom", str(real("HC033A10.c3d")),
                                    "--models", str(tmp_path / "m.toml"), "--mocap", str(tmp_path / "s.mocap")],
                             prog_name="irmocap")
    assert run.exit_code == 2 and "--rom refines a subject taught from a labelled static" in run.output
    run = CliRunner().invoke(main, ["teach", str(real("HC033A01.c3d")), "--markerset", "plug-in-gait", "--rom",
                                    str(tmp_path / "none.c3d"), "--models", str(tmp_path / "m.toml"), "--mocap",
                                    str(tmp_path / "s.mocap")], prog_name="irmocap")
    assert run.exit_code != 0 and "none.c3d does not exist" in run.output
    assert not (tmp_path / "m.toml").exists()


def one_thorax_marker_set() -> irmocap.MarkerSet:
    """Plug-in-Gait as a lab whose trunk has one thorax marker writes it (Hamner 2010's set, for
    one: the sternum and the two acromia): the chest is STRN, LSHO and RSHO, all three rigid (a
    model needs three), the other trunk markers extras."""
    text = (REPO / "cpp/irmocap/skeleton/markersets/plug-in-gait.toml").read_text()
    chest = ('[models.chest]\nrole = "chest"\nmarkers = ["STRN", "LSHO", "RSHO"]\norigin = "STRN"\n'
             'left = "LSHO"\nright = "RSHO"\n')
    text = re.sub(r"\[models\.chest\].*?(?=\n\[models\.pelvis\])", chest, text, flags=re.S)
    return irmocap.MarkerSet.parse(text.replace('name = "plug-in-gait"', 'name = "one-thorax-marker"'),
                                   "one_thorax_marker.toml")


def protocol_score(taught, trial_name: str, seed: int, hide: float, ghosts: int) -> dict:
    _, labelling, mocapdata = eval_modules()
    pts, labels, _ = mocapdata.load(str(real(trial_name)))
    fitter = irmocap.SkeletonFitter(taught["models"], taught["config"])

    def fit_frame(points):
        skeleton = fitter.fit(points).skeleton
        return {j: (None if skeleton[j] is None else np.asarray(skeleton[j])) for j in labelling.JOINT_TRUTH}

    return labelling.score(pts, labels, fit_frame, np.random.default_rng(seed), hide=hide, ghosts=ghosts)


def test_a_chest_whose_static_layout_the_motion_does_not_hold_takes_the_range_of_motions_shape():
    # The subject's static holds the acromia 306 mm apart, its walks 332-339: with the acromia rigid
    # on a three-marker chest, no triangle at the static's distances is there in the walk.
    marker_set = one_thorax_marker_set()
    static = read_labelled_trial(real("PiG_Calibration-FlatFoot-One.c3d"))
    taught = irmocap.teach_from_labelled_static(marker_set, static.labels,
                                                static.positions_mm[static_frame(static, marker_set.required_labels())])
    rom = read_labelled_trial(real("PiG_Motion-FlatFoot-Hole.c3d"))
    learned = irmocap.learn_from_range_of_motion(marker_set, taught, rom.labels, rom.positions_mm)

    def acromia_mm(model) -> float:
        names = list(model.marker_names)
        return float(np.linalg.norm(np.subtract(model.markers_mm[names.index("LSHO")],
                                                model.markers_mm[names.index("RSHO")])))

    walk = rom.positions_mm[:, [rom.labels.index("LSHO"), rom.labels.index("RSHO")]]
    walk_mm = np.nanmedian(np.linalg.norm(walk[:, 0] - walk[:, 1], axis=1))
    chest_before = next(m for m in taught["models"] if m.name == "chest")
    chest_after = next(m for m in learned["models"] if m.name == "chest")
    assert walk_mm - acromia_mm(chest_before) > 25.0
    assert abs(acromia_mm(chest_after) - walk_mm) < 2.0
    assert any("model chest" in n and "layout learned from the trial's mean shape" in n for n in learned["notes"])
    # A model whose static layout the walk holds keeps it, to the bit.
    for before, after in zip(taught["models"], learned["models"]):
        if before.name != "chest":
            assert [tuple(p) for p in after.markers_mm] == [tuple(p) for p in before.markers_mm], before.name
    # The same subject's other walk, by the acceptance protocol: from the static alone the chest's
    # shoulders are 15 mm off and the skeleton falls apart; with the shape the subject moves in it holds.
    assert protocol_score(taught, "PiG_Motion-FlatFoot-One.c3d", 0, 0.0, 0)["limb_accuracy"] < 0.5
    clean = protocol_score(learned, "PiG_Motion-FlatFoot-One.c3d", 0, 0.0, 0)
    hidden = protocol_score(learned, "PiG_Motion-FlatFoot-One.c3d", 0, 0.10, 5)
    assert clean["limb_accuracy"] >= 0.995 and clean["jumps"] == 0
    assert hidden["limb_accuracy"] >= 0.97 and hidden["jumps"] == 0


def test_a_range_of_motion_teaches_how_far_behind_the_ankle_the_foot_goes():
    # A walk keeps the toe within the legs' rule (a quarter of the foot behind the ankle along the
    # pelvis' forward axis): the rule stays. A runner's push-off takes it a third behind (Hamner
    # 2010's runner: 0.35): put into 40 frames of the walk, the rule widens to it.
    marker_set, taught = taught_from("HC033A01.c3d")
    rom = read_labelled_trial(real("HC033A10.c3d"))
    walked = irmocap.learn_from_range_of_motion(marker_set, taught, rom.labels, rom.positions_mm)
    assert walked["config"].toe_behind_fraction == taught["config"].toe_behind_fraction == 0.25
    assert any(n.startswith("range of motion: the foot's marker") and "within the rule's 25.0 %" in n
               for n in walked["notes"])

    P = rom.positions_mm.copy()
    col = {label: i for i, label in enumerate(rom.labels)}
    pushed = 0
    for f in range(len(P)):
        asis = 0.5 * (P[f, col["LASI"]] + P[f, col["RASI"]])
        forward = asis - P[f, col["SACR"]]
        forward[2] = 0.0  # the lab's Z is up
        if not np.all(np.isfinite(forward)) or pushed == 40:
            continue
        forward /= np.linalg.norm(forward)
        for side in "LR":
            ankle, toe = P[f, col[side + "ANK"]], P[f, col[side + "TOE"]]
            length = np.linalg.norm(toe - ankle)
            P[f, col[side + "TOE"]] = ankle + length * (-0.33 * forward - np.sqrt(1 - 0.33**2) * np.array([0, 0, 1.0]))
        pushed += 1
    ran = irmocap.learn_from_range_of_motion(marker_set, taught, rom.labels, P)
    assert ran["config"].toe_behind_fraction >= 0.31
    assert any("the legs' rule takes the trial's" in n for n in ran["notes"])


def test_teaching_says_when_a_chest_holds_its_shoulder_markers_rigid():
    # A set with one thorax marker must hold the acromia rigid on its chest; teaching says what
    # that costs and what to do. The built-in Plug-in-Gait set (acromia loose) gets no such note.
    static = read_labelled_trial(real("PiG_Calibration-FlatFoot-One.c3d"))
    for marker_set, expect in ((one_thorax_marker_set(), True), (irmocap.MarkerSet.builtin("plug-in-gait"), False)):
        taught = irmocap.teach_from_labelled_static(
            marker_set, static.labels, static.positions_mm[static_frame(static, marker_set.required_labels())])
        said = [n for n in taught["notes"] if "shoulder marker(s)" in n]
        assert bool(said) == expect, said
        if expect:
            assert "LSHO, RSHO rigid" in said[0] and "--rom" in said[0]


def test_label_says_a_chest_with_rigid_shoulders_may_need_a_range_of_motion(tmp_path):
    # The runner's case built from the team's own data: a static whose acromia (rigid on a
    # three-marker chest) sit 80 mm closer than in the walk (a shrug, as a T-pose holds them). The
    # chest is then found in too few frames, and `label`'s warning says what to do.
    from irmocap.cli import main

    static = read_labelled_trial(real("PiG_Calibration-FlatFoot-One.c3d"))
    P = static.positions_mm.copy()
    left, right = static.labels.index("LSHO"), static.labels.index("RSHO")
    across = (P[:, left] - P[:, right]) / np.linalg.norm(P[:, left] - P[:, right], axis=1, keepdims=True)
    P[:, left] -= 40.0 * across
    P[:, right] += 40.0 * across
    shrugged = tmp_path / "static.trc"
    irmocap.write_trc(shrugged, static.labels, P, static.rate_hz or 100.0)
    marker_set = tmp_path / "one_thorax_marker.toml"
    marker_set.write_text(re.sub(r"\[models\.chest\].*?(?=\n\[models\.pelvis\])",
                                 '[models.chest]\nrole = "chest"\nmarkers = ["STRN", "LSHO", "RSHO"]\norigin = "STRN"\n'
                                 'left = "LSHO"\nright = "RSHO"\n',
                                 (REPO / "cpp/irmocap/skeleton/markersets/plug-in-gait.toml").read_text(), flags=re.S))
    models, mocap = tmp_path / "models.toml", tmp_path / "subject.mocap"
    taught = CliRunner().invoke(main, ["teach", str(shrugged), "--markerset", str(marker_set), "--models", str(models),
                                       "--mocap", str(mocap)], prog_name="irmocap", catch_exceptions=False)
    assert taught.exit_code == 0, taught.output
    labelled = CliRunner().invoke(main, ["label", str(real("PiG_Motion-FlatFoot-One.c3d")), "--models", str(models),
                                         "--mocap", str(mocap), "--out", str(tmp_path / "out.trc")],
                                  prog_name="irmocap", catch_exceptions=False)
    assert labelled.exit_code == 0, labelled.output
    warning = next(line for line in labelled.output.splitlines() if "model chest found in only" in line)
    assert "LSHO, RSHO are rigid on it" in warning and "--rom" in warning
