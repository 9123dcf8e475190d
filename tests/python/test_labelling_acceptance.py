"""Issue 14's acceptance measure, run on the trials where it already holds: ../shared/eval's own
scorer (labelling.score) and adapter (check_labelling.adapter: plug_in_gait.teach_from_static,
SkeletonFitter.fit frame by frame), so a change that breaks the labelling there fails here.

The full table over every listed trial is in BENCHMARKS.md (`python ../shared/eval/check_labelling.py`);
the trials not asserted here do not reach the thresholds yet (issue 14 stays open)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from shared_eval import eval_modules

EVAL = Path(__file__).resolve().parents[3] / "shared/eval"

# trial -> the conditions asserted: (name, hidden share, ghosts, minimum limb accuracy, most
# jumps or None). The targets are clean 0.995 and hide10 0.97 with no jump; where a trial is not
# there yet the minimum is what it reached (a guard against going back), marked "not yet".
ASSERTED = {
    "PiG_Motion-FlatFoot-One.c3d": [("clean", 0.0, 0, 0.995, 0), ("hide10+5ghosts", 0.10, 5, 0.97, 0)],
    "PiG_Motion-FlatFoot-Hole.c3d": [("clean", 0.0, 0, 0.995, 0), ("hide10+5ghosts", 0.10, 5, 0.97, None)],
    # an ice-hockey shot (another lab, a motion far from a walk)
    "hockey_ti003.c3d": [("clean", 0.0, 0, 0.995, 0), ("hide10+5ghosts", 0.10, 5, 0.97, 0)],
    # children of another lab (one SACR marker): a walk, where the leg ranges learned from the
    # take matter (knee-ankle 30 mm shorter in swing than at the static)
    "HC033A22.c3d": [("clean", 0.0, 0, 0.995, 0), ("hide10+5ghosts", 0.10, 5, 0.97, 0)],
    "HC038A27.c3d": [("clean", 0.0, 0, 0.995, 0), ("hide10+5ghosts", 0.10, 5, 0.97, 0)],
    # a child whose left wrist band was re-strapped after the static, its strap sliding (band
    # 39-64 mm), and a three-marker pelvis that ghosts in a hidden ASIS' place must not bend
    "HC040A40.c3d": [("clean", 0.0, 0, 0.995, 0), ("hide10+5ghosts", 0.10, 5, 0.97, 0)],
    # a child's walk whose first frames hold a cap of foot markers and a leg through the other thigh
    "HC033A10.c3d": [("clean", 0.0, 0, 0.995, 0), ("hide10+5ghosts", 0.10, 5, 0.97, 0)],
    # another subject's wrist shot: a crouched stance, pelvis markers on sliding clothing, a hand
    # held against the thigh, glove markers 130 mm apart
    "hockey_wrist_shot_009.c3d": [("clean", 0.0, 0, 0.995, 0), ("hide10+5ghosts", 0.10, 5, 0.97, 0),
                                  ("hide20+10ghosts", 0.20, 10, 0.90, None)],
    # a child's turn with a three-marker pelvis (LASI, RASI, SACR)
    "HC039A17.c3d": [("clean", 0.0, 0, 0.995, 0), ("hide10+5ghosts", 0.10, 5, 0.97, 0)],
}


@pytest.fixture(scope="module")
def acceptance():
    return eval_modules()


def load_trial(acceptance, trial):
    """(trial points, trial labels, static labels, static frame) as check_labelling takes them:
    the trial's static trial, or its own first complete frame where it has none."""
    check_labelling, _, mocapdata = acceptance
    data = EVAL.parent / "data" / "real"
    points, labels, _ = mocapdata.load(str(data / trial))
    static_name = check_labelling.TRIALS[trial]
    if static_name:
        static_points, static_labels, _ = mocapdata.load(str(data / static_name))
    else:
        static_points, static_labels = points, labels
    return points, labels, static_labels, check_labelling.static_frame(static_points, first=static_name is None)


def measure(acceptance, trial, seed, hide, ghosts):
    """The measure's score of `trial` at one seed, hide and ghosts, as check_labelling runs it."""
    check_labelling, labelling, _ = acceptance
    points, labels, static_labels, static = load_trial(acceptance, trial)
    fit_frame, _ = check_labelling.adapter(static_labels, static)
    return labelling.score(points, labels, fit_frame, np.random.default_rng(seed), hide=hide, ghosts=ghosts)


@pytest.mark.parametrize("trial", sorted(ASSERTED))
def test_the_acceptance_measure_holds(acceptance, trial):
    check_labelling, labelling, _ = acceptance
    points, labels, static_labels, static = load_trial(acceptance, trial)
    for condition, hide, ghosts, minimum, most_jumps in ASSERTED[trial]:
        fit_frame, _ = check_labelling.adapter(static_labels, static)
        score = labelling.score(points, labels, fit_frame, np.random.default_rng(0), hide=hide, ghosts=ghosts)
        assert score["limb_accuracy"] >= minimum, (trial, condition, score["limb_accuracy"], score["per_joint"])
        if most_jumps is not None:
            assert score["jumps"] <= most_jumps, (trial, condition, score["jumps"])


# Issue 14: "recognition never takes its slow path for more than 5 frames in a row on a clean
# trial". hockey_wrist_shot_009's pelvis markers sit on clothing that slides (an ASIS 130 mm
# nearer its PSIS after the turn): its track follows them frame by frame.
SLOW_PATH_TRIALS = [
    "PiG_Motion-FlatFoot-One.c3d", "PiG_Motion-FlatFoot-Hole.c3d", "HC033A10.c3d", "HC033A22.c3d",
    "HC038A11.c3d", "HC038A27.c3d", "HC039A17.c3d", "HC040A40.c3d", "hockey_ti003.c3d",
    "hockey_wrist_shot_009.c3d",
]


@pytest.mark.parametrize("trial", SLOW_PATH_TRIALS)
def test_recognition_tracks_instead_of_searching_on_clean_trials(acceptance, trial):
    import irmocap
    from irmocap import plug_in_gait

    points, _, static_labels, static = load_trial(acceptance, trial)
    models, _ = plug_in_gait.teach_from_static(static_labels, static)
    recognizer = irmocap.ModelRecognizer(models)
    rng = np.random.default_rng(0)
    run = longest = 0
    for frame in points:
        cloud = frame[np.all(np.isfinite(frame), axis=1)]
        before = recognizer.tracked_hits
        recognizer.recognize(cloud[rng.permutation(len(cloud))])
        # every model found where its track put it: no full search this frame
        searched = recognizer.tracked_hits - before < len(models)
        run = run + 1 if searched else 0
        longest = max(longest, run)
    assert longest <= 5, (trial, longest)


@pytest.mark.parametrize("trial", sorted(SLOW_PATH_TRIALS))
def test_a_marker_is_never_two_joints(acceptance, trial):
    """Arms and legs are chosen from one pool of free markers: a hand held low (the hockey
    stance) must not lend its elbow or wrist marker to a leg, nor one knee serve both legs."""
    import irmocap
    from irmocap import plug_in_gait

    points, _, static_labels, static = load_trial(acceptance, trial)
    models, config = plug_in_gait.teach_from_static(static_labels, static)
    fitter = irmocap.SkeletonFitter(models, config)
    rng = np.random.default_rng(0)
    for index, frame in enumerate(points):
        cloud = frame[np.all(np.isfinite(frame), axis=1)]
        fit = fitter.fit(cloud[rng.permutation(len(cloud))])
        used = [p for p in fit.point_of_joint if p >= 0]
        assert len(used) == len(set(used)), (trial, index, fit.labels)


def test_the_wrist_shots_legs_are_its_own_while_its_pelvis_holds(acceptance):
    """hockey_wrist_shot_009's first 200 frames (a crouched stance, hands at knee height, before
    its pelvis markers start to slide): every limb joint right. The legs once took the elbow and
    the opposite wrist markers (nearer the spine than the wide-set knee) and a thigh marker as the
    foot (a tie on the spine rule, which looks at knee and ankle only)."""
    check_labelling, labelling, _ = acceptance
    points, labels, static_labels, static = load_trial(acceptance, "hockey_wrist_shot_009.c3d")
    fit_frame, _ = check_labelling.adapter(static_labels, static)
    score = labelling.score(points[:200], labels, fit_frame, np.random.default_rng(0))
    assert score["limb_accuracy"] >= 0.995, score["per_joint"]


def test_a_forearm_marker_near_the_pelvis_in_a_crouched_static_stays_on_the_forearm(acceptance):
    """The wrist shot is taught from its first frame, a hockey stance with the left forearm at the
    hip: its forearm marker LFRA lies nearer an ASIS than the elbow or the wrist marker, but on the
    forearm's bone. It once rode on the pelvis as a loose marker (and the limb search lost it)."""
    from irmocap import plug_in_gait

    _, _, static_labels, static = load_trial(acceptance, "hockey_wrist_shot_009.c3d")
    models, _ = plug_in_gait.teach_from_static(static_labels, static)
    names = {model.name: list(model.marker_names) for model in models}
    assert names["pelvis"] == ["LASI", "RASI", "LPSI", "RPSI"], names
    limb_extras = {"LUPA", "LFRA", "LFIN", "RUPA", "RFRA", "RFIN", "LTHI", "LTIB", "LHEE", "RTHI", "RTIB", "RHEE"}
    assert not limb_extras & {marker for markers in names.values() for marker in markers}, names


@pytest.mark.parametrize("trial", ["HC033A10.c3d", "HC039A17.c3d", "PiG_Motion-FlatFoot-Hole.c3d"])
def test_a_heel_marker_never_becomes_the_ankle(acceptance, trial):
    """With 20 % hidden and 10 ghosts, a frame with the ankle marker hidden once gave the heel to
    the ankle; the foot's shell then widened (learned like the shank's) until heel-toe fitted it
    and the heel was followed as the ankle for good (22 frames of HC033A10). The foot is rigid."""
    check_labelling, labelling, _ = acceptance
    points, labels, static_labels, static = load_trial(acceptance, trial)
    index = {label: i for i, label in enumerate(labels)}
    fit_frame, _ = check_labelling.adapter(static_labels, static)
    rng = np.random.default_rng(0)
    heel_as_ankle = []
    for f, frame in enumerate(points):
        cloud, _ = labelling.perturb(frame, rng, 0.3, 0.2, 10, return_kept=True)
        joints = fit_frame(cloud)
        for side in "LR":
            ankle = joints[f"{side.lower()}_ankle"]
            heel = frame[index[f"{side}HEE"]]
            if ankle is not None and np.all(np.isfinite(heel)) and np.linalg.norm(ankle - heel) < 2.0:
                heel_as_ankle.append((f, side))
    assert not heel_as_ankle, heel_as_ankle


def test_the_wrist_shots_pelvis_holds_with_a_fifth_of_the_markers_hidden(acceptance):
    """hockey_wrist_shot_009 with 20 % hidden and 10 ghosts, seed 1: its pelvis (hockey pants that
    slide, RASI-RPSI 429 -> 261 mm) comes back from a few frames with two markers hidden with its
    sliding marker beyond the tolerance of its last place, the one point within the drift
    allowance there; the layout must follow it again (0.39 while it stayed unmatched: the hips off,
    the legs lost for the rest of the take)."""
    score = measure(acceptance, "hockey_wrist_shot_009.c3d", seed=1, hide=0.20, ghosts=10)
    assert score["limb_accuracy"] >= 0.90, score["per_joint"]



@pytest.mark.parametrize("trial, seed", [("hockey_wrist_shot_009.c3d", 1), ("PiG_Motion-FlatFoot-Hole.c3d", 0),
                                         ("PiG_Motion-FlatFoot-Hole.c3d", 2)])
def test_a_wrist_band_does_not_jump_when_its_marker_and_the_elbow_hide(acceptance, trial, seed):
    """hide10 seeds whose frames hide a band's followed marker with the elbow: the wrist shot's arm
    chain took an upper-arm marker 480 mm off for the elbow, and from it the glove's finger marker
    and the band's other marker restarted the band (the wrist jumped by the glove's 126 mm, and
    back); PiG Hole's chain took a ghost 33-47 mm from the hidden band marker. No jump."""
    check_labelling, labelling, _ = acceptance
    points, labels, static_labels, static = load_trial(acceptance, trial)
    fit_frame, _ = check_labelling.adapter(static_labels, static)
    score = labelling.score(points, labels, fit_frame, np.random.default_rng(seed), hide=0.10, ghosts=5)
    assert score["jumps"] == 0, score


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_an_arm_whose_markers_are_hidden_is_not_put_on_others_that_contradict_its_memory(acceptance, seed):
    """hockey_ti003 as a small player (static and take 0.75 times as large about the static's
    centroid, as bench/label_variants.py's scaled-0.75), hide10. With the left elbow and band
    hidden, the forearm marker 78 mm from where the elbow's memory put it (gate 34 mm) and the
    upper-arm marker as the wrist were taken; the next frames' rate came from them, the true elbow
    then lay beyond the gate, and continuity held the forearm and finger markers for ten frames
    (3, 2 and 7 jumps at seeds 0-2). No jump."""
    check_labelling, labelling, _ = acceptance
    points, labels, static_labels, static = load_trial(acceptance, "hockey_ti003.c3d")
    centre = np.nanmean(static, axis=0)
    small_static, small_points = (static - centre) * 0.75 + centre, (points - centre) * 0.75 + centre
    fit_frame, _ = check_labelling.adapter(static_labels, small_static)
    score = labelling.score(small_points, labels, fit_frame, np.random.default_rng(seed), hide=0.10, ghosts=5)
    assert score["jumps"] == 0, score


def test_a_larger_subject_is_labelled_with_tolerances_grown_with_its_legs(acceptance):
    """hockey_wrist_shot_009 as a player 1.3 times as large (static and take scaled about the static's
    centroid, as bench/label_variants.py's scaled-1.3), clean: with the limb tolerances measured on
    an adult's walk the shoulder-elbow shell lost the elbow in 68 frames of the shot (0.9818); grown
    with the subject's legs they hold it (0.9999). The real trials, none longer-legged than that
    adult, keep the tolerances as they were."""
    from irmocap import plug_in_gait

    check_labelling, labelling, _ = acceptance
    points, labels, static_labels, static = load_trial(acceptance, "hockey_wrist_shot_009.c3d")
    centre = np.nanmean(static, axis=0)
    large_static, large_points = (static - centre) * 1.3 + centre, (points - centre) * 1.3 + centre
    _, config = plug_in_gait.teach_from_static(static_labels, static)
    _, large_config = plug_in_gait.teach_from_static(static_labels, large_static)
    assert config.arm_accuracy_mm == pytest.approx(45.0)
    assert large_config.arm_accuracy_mm > 1.2 * config.arm_accuracy_mm
    fit_frame, _ = check_labelling.adapter(static_labels, large_static)
    score = labelling.score(large_points, labels, fit_frame, np.random.default_rng(0))
    assert score["limb_accuracy"] >= 0.995, score["per_joint"]


@pytest.mark.parametrize("seed", [1, 2, 9])
def test_a_childs_chest_keeps_its_markers(acceptance, seed):
    """HC040A40, hide10. Seed 1: with T10, CLAV and STRN hidden the chest's full search fitted C7 to
    T2's point and T10 to T12's (one vertebra down, 6 mm rms against the true pose's 16); the
    shoulder fell 44 mm and the arm's chain took the finger marker for the wrist (3 jumps). Seed 2:
    the chest's frame shifted 15 mm when fitted to all its markers after three, and the loose
    shoulder marker went unmatched for three frames (the shoulder 50 mm off, then back). Seed 9: the
    chest, never seen whole (its RBAK 18 mm nearer T10 than in the static), had no layout of its
    own to tell identities by; with STRN seen again in frame 2 it slid one vertebra down and the
    shoulder stayed 44 mm off until frame 30 (then jumped back). No jump."""
    check_labelling, labelling, _ = acceptance
    points, labels, static_labels, static = load_trial(acceptance, "HC040A40.c3d")
    fit_frame, _ = check_labelling.adapter(static_labels, static)
    score = labelling.score(points, labels, fit_frame, np.random.default_rng(seed), hide=0.10, ghosts=5)
    assert score["jumps"] == 0, score


def test_a_child_standing_otherwise_than_in_the_static_keeps_her_chest(acceptance):
    """HC040A40, a fifth of the markers hidden and 10 ghosts. This child's chest is 12-15 mm rms off
    its static's layout in every frame, so three seen rigid markers fitted the taught layout worse
    than three other points of the same shape: seed 2's chest was found slid one vertebra down in
    frame 0, 70-450 mm off until frame 35, and 60-90 mm off until frame 62 (62 frames more than
    25 mm off). Now loose markers decide ties of a fresh search (a slid chest's shoulders are 30 mm
    off their points) and a fresh search also poses the chest in the layout it last showed whole:
    at most a few frames per seed, at the take's start."""
    import irmocap
    from irmocap import plug_in_gait

    check_labelling, labelling, _ = acceptance
    points, labels, static_labels, static = load_trial(acceptance, "HC040A40.c3d")
    models, config = plug_in_gait.teach_from_static(static_labels, static)
    chest = next(i for i, m in enumerate(models) if m.name == "chest")
    rigid = [i for i, slack in enumerate(models[chest].marker_slack_mm) if slack == 0.0]
    row = {label: i for i, label in enumerate(labels)}
    for seed in range(3):
        fitter = irmocap.SkeletonFitter(models, config)
        rng = np.random.default_rng(seed)
        off = []
        for index, frame in enumerate(points):
            cloud, _ = labelling.perturb(frame, rng, 0.3, 0.20, 10, return_kept=True)
            fitter.fit(cloud)
            match = fitter.matches[models[chest].name]
            if not len(match.marker_in_world):
                off.append(index)
                continue
            error = max(np.linalg.norm(np.asarray(match.marker_in_world[i]) - frame[row[models[chest].marker_names[i]]])
                        for i in rigid)
            if error > 25.0:
                off.append(index)
        assert len(off) <= 12, (seed, off)


@pytest.mark.parametrize("seed", [3, 7])
def test_a_chest_found_front_to_back_at_the_start_is_turned_round(acceptance, seed):
    """PiG Hole, the measure's 10 % hidden + 5 ghosts, seeds 3 and 7: in frame 0, C7 (seed 3) or CLAV
    (seed 7) is hidden, and the chest turned front to back (RSHO's point taken for C7, STRN for T10,
    RBAK for CLAV) matches one rigid marker more than the true pose. It was then tracked so for the
    whole take: no arm was found in one frame (limb accuracy 0.58). A tracked pose that matches every
    rigid marker but leaves its loose markers without points is now doubted, and the true pose, of as
    many markers and a clearly lower cost, replaces it; the prediction does not turn it back. (Seed 7
    still has its first 6 frames turned, and the pelvis follows the turned chest until frame 12: 0.957.)"""
    check_labelling, labelling, _ = acceptance
    points, labels, static_labels, static = load_trial(acceptance, "PiG_Motion-FlatFoot-Hole.c3d")
    fit_frame, _ = check_labelling.adapter(static_labels, static)
    score = labelling.score(points, labels, fit_frame, np.random.default_rng(seed), hide=0.10, ghosts=5)
    assert score["limb_accuracy"] >= 0.95, score
    assert score["per_joint"]["l_elbow"] >= 0.95 and score["per_joint"]["r_elbow"] >= 0.95, score


@pytest.mark.parametrize("seed", [5, 7])
def test_a_pelvis_is_never_turned_front_to_back_under_its_chest(acceptance, seed):
    """HC039A17, the measure's 10 % hidden + 5 ghosts, seeds 5 and 7: with LASI hidden in frame 0, the
    three-marker pelvis (LASI, RASI, SACR) fitted the right elbow, the sacrum and RASI turned front
    to back (an elbow hanging beside the hip makes that triangle), and kept it for some 30 frames:
    no leg in them (limb accuracy 0.88 / 0.90). A pelvis is no longer taken turned further from its
    chest than a spine turns (120 degrees)."""
    check_labelling, labelling, _ = acceptance
    points, labels, static_labels, static = load_trial(acceptance, "HC039A17.c3d")
    fit_frame, _ = check_labelling.adapter(static_labels, static)
    score = labelling.score(points, labels, fit_frame, np.random.default_rng(seed), hide=0.10, ghosts=5)
    assert score["limb_accuracy"] >= 0.96, score
    assert min(score["per_joint"][j] for j in ("l_knee", "r_knee", "l_ankle", "r_ankle")) >= 0.95, score


@pytest.mark.parametrize("seed", [1, 2])
def test_a_wrist_band_followed_through_a_fast_swing_keeps_its_marker(acceptance, seed):
    """HC040A40, the measure's 20 % hidden + 10 ghosts (target >= 90 %), seeds 1 and 2. Her left band
    was strapped 42 mm wide after a static that taught 60, and her finger marker sits 61-64 mm from
    both band markers, so only the band's last places tell them apart. With the elbow swinging
    22 mm a frame and the band's markers hidden for two or three frames, their places moved along
    with the elbow were 26-60 mm off, and the finger marker took the followed marker's place for
    the rest of the take (limb accuracy 0.889 / 0.888). Past the band's width of elbow travel the
    band's places now go on at the band's own pace."""
    check_labelling, labelling, _ = acceptance
    points, labels, static_labels, static = load_trial(acceptance, "HC040A40.c3d")
    fit_frame, _ = check_labelling.adapter(static_labels, static)
    score = labelling.score(points, labels, fit_frame, np.random.default_rng(seed), hide=0.20, ghosts=10)
    assert score["limb_accuracy"] >= 0.90, score
    assert score["per_joint"]["l_wrist"] >= 0.70, score


def test_the_static_teaches_where_the_pelvis_hangs_under_the_chest(acceptance):
    """teach_from_static keeps the pelvis model's place in the chest model's frame (both H-Anim: X
    left, Y up, Z forward), so that a chest found before its pelvis carries it (a child's first
    frames with an ASIS hidden): below the chest by a trunk's length, facing the same way within the
    lean of a hockey stance."""
    from irmocap import plug_in_gait

    check_labelling, _, _ = acceptance
    for trial in check_labelling.TRIALS:
        _, _, static_labels, static = load_trial(acceptance, trial)
        _, config = plug_in_gait.teach_from_static(static_labels, static)
        assert config.torso_relation, trial
        below_mm = -config.pelvis_in_chest_mm[1]
        assert 100.0 < below_mm < 600.0, (trial, config.pelvis_in_chest_mm)
        assert max(abs(a) for a in config.pelvis_in_chest_deg) < 60.0, (trial, config.pelvis_in_chest_deg)


@pytest.mark.parametrize("seed", [6, 8])
def test_markers_on_sliding_clothing_are_followed_through_a_lost_frame(acceptance, seed):
    """The wrist shot, the measure's 10 % hidden + 5 ghosts, seeds 6 and 8. The pelvis' ASIS markers
    ride on hockey pants that slide 170 mm against the PSIS markers during the crouch. (1) Seed 6:
    with C7, CLAV and STRN hidden, the chest turned 8 degrees about its two back markers to take
    RASI, 37 mm from the sternum, for the sternum, at 9 mm rms against the layout it showed in the
    frame before (its true markers fit that layout at 1 mm); a tracked pose that strains a fresh
    layout by more than half a tolerance per frame is now not the model's. (2) Seed 8: the pelvis,
    lost for one frame with two markers hidden, came back with every marker where the track had
    them but RASI beyond the skin's drift from the static, was refused, found afresh without RASI,
    and never took RASI again (limb accuracy 0.51 / 0.52, legs lost for the rest of the take); a
    layout now follows its markers through a gap of a few frames whether or not it had left the
    skin's drift before."""
    check_labelling, labelling, _ = acceptance
    points, labels, static_labels, static = load_trial(acceptance, "hockey_wrist_shot_009.c3d")
    fit_frame, _ = check_labelling.adapter(static_labels, static)
    score = labelling.score(points, labels, fit_frame, np.random.default_rng(seed), hide=0.10, ghosts=5)
    assert score["limb_accuracy"] >= 0.97 and score["jumps"] == 0, score


def test_a_marker_hidden_for_a_frame_leaves_the_other_models_point_beside_it(acceptance):
    """The wrist shot measured by a noisier lab (1 mm on every marker, the static included), 10 %
    hidden + 5 ghosts, seed 0. In the crouch the chest's sternum marker, hidden for one frame, was
    given the pelvis' RASI 37 mm from it: the drifted-marker rule took any lone point within twice
    the skin's drift (72 mm) of the place. The pelvis then lost RASI and the legs for the rest of
    the take (0.53). A place the model showed k frames ago now gives the marker at most one
    tolerance a frame to have slid from it."""
    check_labelling, labelling, _ = acceptance
    points, labels, static_labels, static = load_trial(acceptance, "hockey_wrist_shot_009.c3d")
    noise = np.random.default_rng(123)
    static = static + noise.normal(0.0, 1.0, static.shape)
    points = points + noise.normal(0.0, 1.0, points.shape)
    fit_frame, _ = check_labelling.adapter(static_labels, static)
    score = labelling.score(points, labels, fit_frame, np.random.default_rng(0), hide=0.10, ghosts=5)
    assert score["limb_accuracy"] >= 0.97 and score["jumps"] == 0, score


def test_a_wrist_chosen_beyond_a_refused_elbow_goes_with_it(acceptance):
    """The ice-hockey shot, the measure's 10 % hidden + 5 ghosts, seed 5, frame 366: with the elbow
    and the band's followed marker hidden, a point 136 mm from the elbow's last place was taken for
    the elbow, and in its shell the forearm marker (73 mm from the band's other marker on an 80 mm
    band) for the wrist. The history then refused the elbow but kept the wrist: it jumped 52 mm to
    the forearm marker and back (2 jumps). A limb joint chosen beyond a parent the history refused
    goes too unless its own memory expects it there."""
    score = measure(acceptance, "hockey_ti003.c3d", seed=5, hide=0.10, ghosts=5)
    assert score["jumps"] == 0 and score["limb_accuracy"] >= 0.97, score


@pytest.mark.parametrize("seed", [0, 1])
def test_the_wrist_shot_at_120_hz_keeps_its_torso_and_legs(acceptance, seed):
    """The wrist shot taken at 120 Hz instead of 240 (every second frame: the rate of many labs),
    the measure's 10 % hidden + 5 ghosts. Two rules that counted in frames did not hold at half the
    rate. (1) In the crouch the chest, its sternum hidden, took the pelvis' RASI 33-37 mm away for
    it whenever the pelvis had been missed the frame before (two of its markers hidden): only a
    track seen in the last frame owned its markers' places; a coasting one now does too. (2) The
    hip-knee range, which follows the hip joint centres carried by sliding hockey pants, grew at most
    2 mm a frame while the pants slide 5.6 mm a frame at 120 Hz: the right leg was lost for 200
    frames. It now grows by up to half the thigh's tolerance a frame while the pelvis' layout is
    followed. Before: 0.57 with 10 jumps."""
    check_labelling, labelling, _ = acceptance
    points, labels, static_labels, static = load_trial(acceptance, "hockey_wrist_shot_009.c3d")
    fit_frame, _ = check_labelling.adapter(static_labels, static)
    score = labelling.score(points[::2].copy(), labels, fit_frame, np.random.default_rng(seed), hide=0.10, ghosts=5)
    assert score["limb_accuracy"] >= 0.97 and score["jumps"] == 0, score


def test_a_ghost_in_a_hidden_asis_place_does_not_bend_a_three_marker_pelvis(acceptance):
    """HC039A17 at 50 Hz (every second frame), the measure's 10 % hidden + 5 ghosts, seed 2, frame 60:
    with RASI hidden, a ghost in its place fitted the three-marker pelvis' (LASI, RASI, SACR) last
    shape at 4.5 mm rms, under the 6 mm (half the tolerance) allowed, and turned the pelvis 25 degrees
    about LASI-SACR: the right leg was lost for 15 frames (0.923). A pelvis' three markers on bone
    change their shape by at most 0.4 mm a frame and 2.1 mm over six in six children's walks; a quarter
    of the tolerance is now allowed."""
    check_labelling, labelling, _ = acceptance
    points, labels, static_labels, static = load_trial(acceptance, "HC039A17.c3d")
    fit_frame, _ = check_labelling.adapter(static_labels, static)
    score = labelling.score(points[::2].copy(), labels, fit_frame, np.random.default_rng(2), hide=0.10, ghosts=5)
    assert score["limb_accuracy"] >= 0.95, score
    assert min(score["per_joint"][j] for j in ("r_knee", "r_ankle", "r_metatarsal")) >= 0.93, score


def test_a_foot_hidden_as_its_shank_starts_to_swing_is_taken_back(acceptance):
    """HC038A11 at 50 Hz (every second frame), the measure's 10 % hidden + 5 ghosts, seed 1, frames
    99-116: the left ankle, last seen as the shank stood still at the end of its stance, was hidden for
    two frames while the shank began its swing (3, 8, 16, 24 mm a frame). Its memory, extrapolated at
    the still shank's rate, was 48 mm off when LANK came back, outside the gate of 30 mm plus the rate,
    so the chain of stand-ins won: the foot then drifted 150-230 mm off, took LANK for the toe, and was
    lost for 15 frames (left metatarsal 0.872). The gate now also grows with how fast the segment's
    rate changes, learned from its last measurements, by the square of the frames since."""
    check_labelling, labelling, _ = acceptance
    points, labels, static_labels, static = load_trial(acceptance, "HC038A11.c3d")
    fit_frame, _ = check_labelling.adapter(static_labels, static)
    score = labelling.score(points[::2].copy(), labels, fit_frame, np.random.default_rng(1), hide=0.10, ghosts=5)
    assert min(score["per_joint"][j] for j in ("l_knee", "l_ankle", "l_metatarsal")) >= 0.95, score
    assert score["limb_accuracy"] >= 0.97 and score["jumps"] == 0, score


def test_a_layout_moves_on_with_the_markers_seen_while_one_is_hidden(acceptance):
    """The wrist shot at 80 Hz (every third frame), the measure's 10 % hidden + 5 ghosts, seed 1,
    frames 70-74: one pelvis marker hidden in each of four frames while RASI slid 6-7 mm a frame on
    the hockey pants. A layout was learned or followed only from frames with every marker seen, so it
    stood still; with all four seen again RASI lay 25 mm off its place and was never taken again, the
    pelvis was lost at the next hidden marker and found on the elbow and a forearm marker (0.50 with
    5 jumps). A marker hidden now leaves the seen markers' places moving on with them."""
    check_labelling, labelling, _ = acceptance
    points, labels, static_labels, static = load_trial(acceptance, "hockey_wrist_shot_009.c3d")
    fit_frame, _ = check_labelling.adapter(static_labels, static)
    score = labelling.score(points[::3].copy(), labels, fit_frame, np.random.default_rng(1), hide=0.10, ghosts=5)
    assert score["limb_accuracy"] >= 0.97 and score["jumps"] == 0, score


@pytest.mark.parametrize("drop_mm", [500, 900])
def test_a_chest_far_below_its_pelvis_is_not_this_actors(acceptance, drop_mm):
    """Another lab's running trial (a chest of one thorax marker and the acromia, taught in a T-pose):
    a chest triangle matched on shank and foot markers about 900 mm below the pelvis found in the
    same frame, and arms were hung on foot markers for several frames. Here PiG One's chest markers
    are moved that far down in one frame: the chest and the pelvis are both found, and a skeleton was
    fitted. A pelvis further than 1.5 spine lengths (the static's chest-pelvis offset) from where the
    static put it in the chest's frame now sends the last valid skeleton, with its own status."""
    check_labelling, _, mocapdata = acceptance
    import irmocap
    from irmocap import plug_in_gait

    points, labels, static_labels, static = load_trial(acceptance, "PiG_Motion-FlatFoot-One.c3d")
    models, config = plug_in_gait.teach_from_static(static_labels, static)
    fitter = irmocap.SkeletonFitter(models, config)
    frame = points[10].copy()
    assert fitter.fit(frame[~np.isnan(frame[:, 0])]).fitted
    chest = [labels.index(label) for label in ("C7", "T10", "CLAV", "STRN", "RBAK", "LSHO", "RSHO")]
    frame[chest] -= drop_mm * np.asarray(config.world_up)
    fitter.reset()
    fit = fitter.fit(frame[~np.isnan(frame[:, 0])])
    assert fitter.matches["chest"].found and fitter.matches["pelvis"].found
    assert fit.status == "chest and pelvis apart (last valid skeleton)", fit.status


@pytest.mark.parametrize("offset_mm", [10.0, 12.0, 16.0])
def test_three_points_with_a_ghost_do_not_pose_a_four_marker_pelvis(acceptance, offset_mm):
    """PiG One at 10 % hidden, seed 8: with RASI and RPSI hidden, a ghost near RPSI's place posed the
    pelvis with the seen LASI and LPSI at 5.4 mm rms (2.3 the frame before); the right leg then took
    the heel for the ankle and a ghost for the knee, two jumps. Three points posing a model of four
    have no fourth to show a stray one: they are now held to a three-marker model's bound on its
    shape (a quarter of the tolerance a frame since their layout was seen). Here the walk is tracked
    clean, then RASI and RPSI are hidden and a point put 10-16 mm from where RPSI is (nearer, 4-8 mm,
    it bends the triangle by 1.5-2.8 mm rms, as much as skin does: taken)."""
    import irmocap
    from irmocap import plug_in_gait

    points, labels, static_labels, static = load_trial(acceptance, "PiG_Motion-FlatFoot-One.c3d")
    models, config = plug_in_gait.teach_from_static(static_labels, static)
    fitter = irmocap.SkeletonFitter(models, config)
    for f in range(54):
        frame = points[f]
        fitter.fit(frame[~np.isnan(frame[:, 0])])
    frame = points[54].copy()
    rpsi, rasi = labels.index("RPSI"), labels.index("RASI")
    # Away from the other pelvis markers, so that the stray point bends the triangle.
    away = frame[rpsi] - 0.5 * (frame[labels.index("LPSI")] + frame[labels.index("LASI")])
    ghost = frame[rpsi] + offset_mm * (np.cross(away, config.world_up) / np.linalg.norm(np.cross(away, config.world_up)))
    seen = [i for i in range(len(labels)) if i not in (rpsi, rasi) and np.isfinite(frame[i, 0])]
    cloud = np.vstack([frame[seen], ghost])
    fit = fitter.fit(cloud)
    pelvis = fitter.matches["pelvis"]
    assert len(cloud) - 1 not in list(pelvis.point_of_marker), "the ghost was taken for a pelvis marker"
    assert fit.fitted
    for joint, label in (("r_knee", "RKNE"), ("r_ankle", "RANK")):
        q = fit.skeleton[joint]
        assert q is not None and np.linalg.norm(np.asarray(q) - frame[labels.index(label)]) < 2.0, joint


def test_a_leg_lost_while_its_thigh_grew_is_found_again(acceptance):
    """The wrist shot, 20 % hidden and 10 ghosts, seed 5: the right knee a stand-in for nine frames
    while its hip-knee distance grew 484 -> 518 mm (hip centres on sliding clothing); the learned
    thigh range, not measured, faded back, and the knee lay beyond every shell for the rest of the
    take (the right leg missing in 460 of the last 477 frames, limb accuracy 0.77). A leg lost
    after it was followed widens its thigh's shell until it is found again."""
    score = measure(acceptance, "hockey_wrist_shot_009.c3d", seed=5, hide=0.20, ghosts=10)
    assert score["per_joint"]["r_knee"] >= 0.9, score["per_joint"]
    assert score["limb_accuracy"] >= 0.90, score["per_joint"]


def test_a_chest_turned_round_against_its_head_is_let_go(acceptance):
    """PiG Hole, hide10 seed 7: with CLAV hidden in the first frames the chest fits its layout turned
    front to back (6.6 mm rms against the true pose's 7.0) and was followed for six frames with every
    limb lost, while the cap, all four markers seen, faced the other way (a head turned 180 degrees
    against its chest). The head's turn against the chest taught from the static lets it go."""
    score = measure(acceptance, "PiG_Motion-FlatFoot-Hole.c3d", seed=7, hide=0.10, ghosts=5)
    assert score["limb_accuracy"] >= 0.97 and score["jumps"] == 0, score


def test_chains_the_history_cannot_tell_apart_are_told_apart_by_their_shells(acceptance):
    """HC039A17, hide10 seed 3: early in the take the left knee was followed but no ankle yet, and
    of the chains through that knee the first found took the right heel beside the left ankle (8 mm
    off the foot's length, the ankle 0.3): the ankle jumped 108 mm to its marker a frame later."""
    score = measure(acceptance, "HC039A17.c3d", seed=3, hide=0.10, ghosts=5)
    assert score["jumps"] == 0, score


def test_three_chest_markers_with_no_shoulder_near_are_no_chest(acceptance):
    """PiG Hole, hide10 seed 5: in the take's first frame, with C7, STRN and RBAK hidden, the chest
    was posed afresh on the cap's two front-left markers and the clavicle (three points at its
    distances, neither shoulder marker near where that pose puts them). The head lost its markers,
    the pelvis was sought within the wrong chest's reach, and that skeleton's history refused the
    true joints for six frames (0.968). Three rigid markers found afresh need a loose one near."""
    score = measure(acceptance, "PiG_Motion-FlatFoot-Hole.c3d", seed=5, hide=0.10, ghosts=5)
    assert score["limb_accuracy"] >= 0.97 and score["jumps"] == 0, score


def test_a_pelvis_carried_from_the_static_is_put_on_its_two_seen_markers(acceptance):
    """PiG One, hide10 seed 5: in the take's second frame both PSIS were hidden, and the pelvis,
    carried by the chest as the static held them, put the right ASIS 49 mm off its marker; the hip
    jumped 53 mm once the pelvis was seen. The two ASIS seen, at their layout's distance, place it."""
    score = measure(acceptance, "PiG_Motion-FlatFoot-One.c3d", seed=5, hide=0.10, ghosts=5)
    assert score["limb_accuracy"] >= 0.97 and score["jumps"] == 0, score



def noisier_hc039a17(acceptance):
    """HC039A17 from a noisier lab, as bench/label_variants.py's noisier: 1 mm more noise on every
    marker of the static and the take (a fixed seed); (take points, labels, fit_frame)."""
    check_labelling, _, _ = acceptance
    points, labels, static_labels, static = load_trial(acceptance, "HC039A17.c3d")
    noise = np.random.default_rng(123)
    static = static + noise.normal(0.0, 1.0, static.shape)
    points = points + noise.normal(0.0, 1.0, points.shape)
    order = [labels.index(label) for label in static_labels if label in labels]
    points, labels = points[:, order], [labels[i] for i in order]
    keep = [i for i, label in enumerate(static_labels) if label in labels]
    static, static_labels = static[keep], [static_labels[i] for i in keep]
    fit_frame, _ = check_labelling.adapter(static_labels, static)
    return points, labels, fit_frame


def test_a_hidden_wrist_is_found_where_its_band_walks_not_where_a_stood_in_elbow_moves_it(acceptance):
    """HC039A17 from a noisier lab, hide10, seed 0. Frame 123: the left elbow's marker hidden,
    its stand-in 33 mm off; the band's state was stored with it. Frame 124: the elbow seen again,
    the band's places moved with it lay 33 mm off its markers, seen where they were, and the wrist
    stood in 64 mm off (then 96), a jump there and one back. The band's own pace puts its markers
    where they are: no jump of the wrist."""
    _, labelling, _ = acceptance
    points, labels, fit_frame = noisier_hc039a17(acceptance)

    def left_wrist_only(frame_points):
        out = fit_frame(frame_points)
        return {"l_wrist": out.get("l_wrist")}

    score = labelling.score(points, labels, left_wrist_only, np.random.default_rng(0), hide=0.10, ghosts=5)
    assert score["jumps"] == 0, score["per_joint"]["l_wrist"]


def test_a_chest_predicted_a_vertebra_off_after_a_coasted_frame_keeps_its_markers(acceptance):
    """HC039A17 from a noisier lab, hide10, seed 0. Frame 122: C7, STRN and RBAK hidden, the chest
    coasted. Frame 123: its prediction 30 mm off, C7's place nearer T2's point than its own, and the
    tracked fit took T2's point for C7 (5.66 mm rms); the layout followed on from it, the true back
    markers were refused two frames later, the chest coasted with the shoulder 16.5 mm off, and the
    elbow jumped. Recentred on its points after a coasted frame, the prediction finds each marker's
    own point: no jump at all."""
    _, labelling, _ = acceptance
    points, labels, fit_frame = noisier_hc039a17(acceptance)
    score = labelling.score(points, labels, fit_frame, np.random.default_rng(0), hide=0.10, ghosts=5)
    assert score["jumps"] == 0, score


@pytest.mark.parametrize("hidden, kept", [(("LTOE",), ("l_knee", "l_ankle")), (("LWRA", "LWRB"), ("l_elbow",))])
def test_a_marker_hidden_longer_than_its_stand_in_lasts_leaves_the_joints_above_it(acceptance, hidden, kept):
    """PiG One with the left toe (or both wrist band markers) hidden for 46 frames, 14-59 (0.46 s,
    an occlusion as long as a hand behind the body), the measure's noise and nothing else hidden.
    The toe's stand-in lasts predict_frames (10); after it no chain reached the foot, and the knee
    and ankle, seen all along, were dropped with it for the rest of the gap (0.871; the elbow 0.859
    for the band). A chain now may end at its first joint neither seen nor standing in, where the
    history follows every joint it has and no whole chain is found."""
    check_labelling, labelling, _ = acceptance
    points, labels, static_labels, static = load_trial(acceptance, "PiG_Motion-FlatFoot-One.c3d")
    points = points.copy()
    for label in hidden:
        points[14:60, labels.index(label)] = np.nan
    fit_frame, _ = check_labelling.adapter(static_labels, static)
    score = labelling.score(points, labels, fit_frame, np.random.default_rng(0))
    assert min(score["per_joint"][j] for j in kept) == 1.0, score
    assert score["limb_accuracy"] >= 0.995 and score["jumps"] == 0, score


@pytest.mark.parametrize("trial, hidden, kept", [("PiG_Motion-FlatFoot-One.c3d", "LKNE", ("l_ankle", "l_metatarsal")),
                                                 ("HC033A10.c3d", "LELB", ("l_wrist",))])
def test_a_joint_hidden_between_two_seen_markers_keeps_the_limb_below_it(acceptance, trial, hidden, kept):
    """The knee (or the elbow) hidden for 46 frames, 14-59, the measure's noise and nothing else
    hidden. The knee's stand-in, extrapolated at its last rate, drifted until the seen ankle left its
    shell (8 frames) or ran out after predict_frames, and the seen ankle and toe went with it (PiG
    One 0.859; the child's wrist 0.841). A stand-in with a seen child the history follows is now
    placed on the circle at its last distances from its parent and its child, and goes on from
    there; seen again, the marker takes its joint back."""
    check_labelling, labelling, _ = acceptance
    points, labels, static_labels, static = load_trial(acceptance, trial)
    points = points.copy()
    points[14:60, labels.index(hidden)] = np.nan
    fit_frame, _ = check_labelling.adapter(static_labels, static)
    score = labelling.score(points, labels, fit_frame, np.random.default_rng(0))
    assert min(score["per_joint"][j] for j in kept) == 1.0, score
    assert score["limb_accuracy"] >= 0.995 and score["jumps"] == 0, score


def take_with_gaps(acceptance, trial):
    """load_trial's (points, labels, static labels, static) with the take as bench/label_variants.py's
    `gaps` hides it (its own function, the same seed)."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))
    from label_variants import hidden_in_runs

    _, _, mocapdata = acceptance
    points, labels, static_labels, static = load_trial(acceptance, trial)
    rate_hz = mocapdata.load(str(EVAL.parent / "data" / "real" / trial))[2]
    return hidden_in_runs(points, rate_hz, np.random.default_rng(11)), labels, static_labels, static


@pytest.mark.parametrize("trial, at_least", [("PiG_Motion-FlatFoot-One.c3d", 0.94), ("hockey_ti003.c3d", 0.93)])
def test_occlusion_in_runs_leaves_the_limbs_seen_around_it(acceptance, trial, at_least):
    """bench/label_variants.py's `gaps`: every marker hidden in runs of 0.05-0.45 s until they add up
    to a tenth of the take, as cameras lose markers (not frame by frame, as the measure does), clean.
    78d18a0 reached 0.836 (PiG One) and 0.813 (the hockey shot): a hidden toe or knee took the seen
    joints of its limb with it. Not yet the measure's 0.995 (BENCHMARKS: the wrist band, a torso
    under long runs): a guard against going back."""
    check_labelling, labelling, _ = acceptance
    points, labels, static_labels, static = take_with_gaps(acceptance, trial)
    fit_frame, _ = check_labelling.adapter(static_labels, static)
    score = labelling.score(points, labels, fit_frame, np.random.default_rng(0))
    assert score["limb_accuracy"] >= at_least, score


def test_a_pelvis_is_not_found_on_the_last_frames_limb_markers(acceptance):
    """The hockey wrist shot under `gaps` (as above), clean: RASI and RPSI hidden together for a
    third of a second, the pelvis carried by its chest, then found on the left band's LWRB, LUPA on
    the upper arm and LASI, 102 degrees turned against the chest (under the recognizer's reach of a
    spine's turn), and held for the rest of the take: the legs were lost in 409 frames (0.66). A
    pelvis taking a point that was one of the actor's limb markers in the last frame, away from
    where that pelvis marker was, is not this pelvis."""
    import irmocap
    from irmocap import plug_in_gait

    check_labelling, labelling, _ = acceptance
    points, labels, static_labels, static = take_with_gaps(acceptance, "hockey_wrist_shot_009.c3d")
    models, config = plug_in_gait.teach_from_static(static_labels, static)
    fitter = irmocap.SkeletonFitter(models, config)
    pelvis_labels = {"LASI", "RASI", "LPSI", "RPSI", "SACR"}
    rng = np.random.default_rng(0)
    wrong = []
    for frame, truth in enumerate(points):
        seen = np.flatnonzero(np.isfinite(truth[:, 0]))
        cloud = truth[seen] + rng.normal(0.0, 0.3, (len(seen), 3))
        fitter.fit(cloud)
        pelvis = fitter.matches["pelvis"]
        if not pelvis.found:
            continue
        for p in pelvis.point_of_marker:
            if p >= 0 and labels[seen[p]] not in pelvis_labels:
                wrong.append((frame, labels[seen[p]]))
    assert not wrong, wrong[:10]
    fit_frame, _ = check_labelling.adapter(static_labels, static)
    score = labelling.score(points, labels, fit_frame, np.random.default_rng(0))
    assert score["limb_accuracy"] >= 0.85, score


def test_a_lost_pelvis_on_clothing_that_slid_is_found_again_once_its_markers_are_back(acceptance):
    """Item 4: "a lost torso is found again within 5 frames of its markers coming back". The hockey
    wrist shot under `gaps` with the measure's 10 % hidden + 5 ghosts (seed 0): the pelvis markers on
    the pants slide (RASI-LPSI 434 mm at the static, 303 mm late in the take); lost behind 100 frames of
    hidden markers, the pelvis was never found again (no triple of its points at the taught distances),
    and the legs went with it. Every frame whose cloud holds all four pelvis markers after the pelvis
    was lost must see it found again within 5 frames, on its own markers."""
    import irmocap
    from irmocap import plug_in_gait

    _, labelling, _ = acceptance
    points, labels, static_labels, static = take_with_gaps(acceptance, "hockey_wrist_shot_009.c3d")
    models, config = plug_in_gait.teach_from_static(static_labels, static)
    fitter = irmocap.SkeletonFitter(models, config)
    pelvis_labels = ["LASI", "RASI", "LPSI", "RPSI"]
    index = {label: i for i, label in enumerate(labels)}
    rng = np.random.default_rng(0)
    lost_since, back_since, refound, late = None, None, [], []
    for frame, truth in enumerate(points):
        cloud, kept = labelling.perturb(truth, rng, 0.3, 0.10, 5, return_kept=True)
        fitter.fit(cloud)
        pelvis = fitter.matches["pelvis"]
        all_back = all(index[label] in kept for label in pelvis_labels)
        if pelvis.found:
            if lost_since is not None:
                refound.append((lost_since, frame if back_since is None else back_since, frame))
            lost_since = back_since = None
            continue
        if lost_since is None:
            lost_since = frame
        if all_back and back_since is None:
            back_since = frame
        if back_since is not None and frame - back_since >= 5:
            late.append((lost_since, back_since))
            back_since = None  # counted once per return
    assert not late, f"lost at, markers back at: {late}; found again: {refound}"
    assert any(back - lost > 50 for lost, back, _ in refound), f"the take's long loss was not met: {refound}"
