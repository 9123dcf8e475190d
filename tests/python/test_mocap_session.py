"""Issue 3 in a session: a rendered, replayed actor gives models and skeletons frame by frame."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import irmocap
from irmocap import simulate

FPS = 60.0
FRAMES = 45


@pytest.fixture(scope="module")
def actor_session(tmp_path_factory) -> tuple[Path, irmocap.SyntheticActor, np.ndarray]:
    """The synthetic actor walking towards the thesis' two cameras, rendered to a PNG session."""
    actor = irmocap.SyntheticActor()
    poses = [actor.pose("walking", f / FPS) for f in range(FRAMES)]
    positions = np.stack([p["markers_mm"] for p in poses])
    truth = np.stack([p["truth_mm"] for p in poses])
    folder = tmp_path_factory.mktemp("actor")
    irmocap.render_session(folder / "rec", simulate.thesis_rig(2), positions, FPS, marker_names=poses[0]["labels"])
    irmocap.save_models(folder / "models.toml", actor.models())
    actor.config().save(folder / "actor.mocap")
    return folder, actor, truth


def test_frames_carry_models_and_skeletons(actor_session) -> None:
    folder, _, truth = actor_session
    complete = 0
    with irmocap.Session(source=f"replay:{folder / 'rec'}", models=folder / "models.toml",
                         mocap=folder / "actor.mocap") as s:
        assert "mocap" in s.module_names
        for fc in s:
            vest = fc.models["vest"]
            assert vest.found
            rotation, translation = vest.world_from_model
            assert rotation.shape == (3, 3) and translation.shape == (3,)
            skeleton = fc.skeleton
            complete += skeleton.is_complete
            wrist = skeleton["l_wrist"]
            if wrist is not None:
                assert np.linalg.norm(wrist - truth[fc.index, irmocap.JOINT_NAMES.index("l_wrist")]) < 5.0
            assert fc.skeleton_fit.fitted
            # The wrist's label points at a 3D marker of this frame.
            labels = fc.skeleton_fit.labels
            if "l_wrist" in labels:
                assert np.allclose(fc.markers3d[labels["l_wrist"]], wrist)
            assert set(fc.free_markers) <= set(range(len(fc.markers3d)))
    assert complete >= FRAMES - 2


class SeesTheModelsBeforeTheSkeleton(irmocap.Module):
    def __init__(self):
        super().__init__()
        self.seen = []

    def name(self):
        return "between"

    def process(self, frame):
        self.seen.append((frame.models["vest"].found, frame.skeleton_fit is None or not frame.skeleton_fit.fitted))


def test_a_module_runs_between_the_models_and_the_skeleton(actor_session) -> None:
    folder, _, _ = actor_session
    between = SeesTheModelsBeforeTheSkeleton()
    with irmocap.Session(source=f"replay:{folder / 'rec'}", models=folder / "models.toml",
                         mocap=folder / "actor.mocap") as s:
        s.add_module(between, before="mocap")
        names = s.module_names
        assert names.index("track") < names.index("between") < names.index("mocap")
        fitted = sum(fc.skeleton_fit.fitted for fc in s)
    assert fitted >= FRAMES - 2
    assert len(between.seen) == FRAMES and all(found and no_skeleton_yet for found, no_skeleton_yet in between.seen)
    with irmocap.Session(source=f"replay:{folder / 'rec'}", models=folder / "models.toml") as s:
        with pytest.raises(ValueError, match="no module 'mocap' to run before"):
            s.add_module(SeesTheModelsBeforeTheSkeleton(), before="mocap")


def test_a_new_config_reaches_the_running_fitter(actor_session) -> None:
    folder, actor, _ = actor_session
    narrow = actor.config()
    narrow.arm_accuracy_mm = 0.001  # shells too thin for any arm
    with irmocap.Session(source=f"replay:{folder / 'rec'}", models=actor.models(), mocap=actor.config()) as s:
        arms = []
        for fc in s:
            if fc.index == 10:
                s.mocap_config = narrow
            arms.append(fc.skeleton["l_elbow"] is not None)
        assert s.mocap_config.arm_accuracy_mm == pytest.approx(0.001)
    assert all(arms[:10])
    assert not any(arms[15:]), "a few frames may already be in flight, later ones must see the change"
    with irmocap.Session(source=f"replay:{folder / 'rec'}") as plain:
        assert plain.mocap_config is None
        with pytest.raises(ValueError, match="no actor"):
            plain.mocap_config = narrow


def test_models_without_an_actor_are_tracked(actor_session) -> None:
    folder, _, _ = actor_session
    with irmocap.Session(source=f"replay:{folder / 'rec'}", models=folder / "models.toml") as s:
        for fc in s:
            assert fc.skeleton is None
            assert fc.models["head"].found


def test_fitter_on_a_numpy_array_alone() -> None:
    actor = irmocap.SyntheticActor()
    fitter = irmocap.SkeletonFitter(actor.models(), actor.config())
    pose = actor.pose("waving", 0.3)
    rng = np.random.default_rng(0)
    order = rng.permutation(len(pose["markers_mm"]))
    fit = fitter.fit(pose["markers_mm"][order])
    assert fit.fitted and fit.skeleton.is_complete
    for joint, point in fit.labels.items():
        if joint in pose["labels"]:
            assert pose["labels"][order[point]] == joint
    assert np.allclose(fit.skeleton.positions_mm[irmocap.JOINT_NAMES.index("r_wrist")],
                       pose["truth_mm"][irmocap.JOINT_NAMES.index("r_wrist")])
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        fitter.fit(np.zeros((4, 2)))


def test_models_and_mocap_files_round_trip(tmp_path) -> None:
    actor = irmocap.SyntheticActor()
    irmocap.save_models(tmp_path / "models.toml", actor.models())
    loaded = irmocap.load_models(tmp_path / "models.toml")
    assert [m.name for m in loaded] == ["head", "vest"]
    assert loaded[1].marker_names == actor.models()[1].marker_names
    assert np.allclose(loaded[0].markers_mm, actor.models()[0].markers_mm)
    config = actor.config()
    tolerances = config.segment_tolerance
    tolerances.knee_ankle_mm = 20.0
    config.segment_tolerance = tolerances
    config.limb_models = [irmocap.LimbModel("l_wrist", "head", [0.0, 1.0, 2.0])]
    config.save(tmp_path / "actor.mocap")
    again = irmocap.MocapConfig.load(tmp_path / "actor.mocap")
    assert again.to_toml() == config.to_toml()
    assert again.segment_tolerance.knee_ankle_mm == 20.0
    assert again.limb_models[0].joint == "l_wrist" and list(again.limb_models[0].joint_in_model_mm) == [0, 1, 2]
    (tmp_path / "bad.toml").write_text('format = "irmocap.models/1"\n[[model]]\nname = "cap"\n')
    with pytest.raises(irmocap.FileError, match="model 'cap'.*tolerance_mm"):
        irmocap.load_models(tmp_path / "bad.toml")


def test_teaching_from_an_array_warns_about_symmetry() -> None:
    square = np.array([[0, 0, 1000], [100, 0, 1000], [100, 100, 1000], [0, 100, 1000]], dtype=float)
    model = irmocap.teach_model("square", square, tolerance_mm=3.0)
    assert np.allclose(model.markers_mm[0], 0.0)
    problems = irmocap.check_distinct(model)
    assert problems and "symmetric" in problems[0]
    moved = square.copy()
    moved[2] += [25.0, 10.0, 0.0]
    assert irmocap.check_distinct(irmocap.teach_model("kite", moved, tolerance_mm=3.0)) == []
    rotation, translation = irmocap.frame_from_markers(square[0], square[1], square[3])
    grown = irmocap.add_marker(model, rotation, translation, [50.0, 50.0, 1060.0])
    assert len(grown.markers_mm) == 5 and len(model.markers_mm) == 4


def test_initial_pose_teaches_an_actor_from_unlabeled_markers() -> None:
    actor = irmocap.SyntheticActor(heading_deg=30.0)
    tpose = actor.pose("tpose", 0.0)
    rng = np.random.default_rng(4)
    order = rng.permutation(len(tpose["markers_mm"]))
    taught = irmocap.teach_from_initial_pose(tpose["markers_mm"][order] + rng.normal(0, 0.3, (len(order), 3)))
    for joint, point in taught["labels"].items():
        assert tpose["labels"][order[point]] == joint
    assert [m.name for m in taught["models"]] == ["head", "vest"]
    assert taught["config"].left.elbow_wrist_mm == pytest.approx(actor.config().left.elbow_wrist_mm, abs=1.5)
    fitter = irmocap.SkeletonFitter(taught["models"], taught["config"])
    assert fitter.fit(actor.pose("walking", 0.5)["markers_mm"]).skeleton.is_complete
    with pytest.raises(ValueError, match="T-pose"):
        irmocap.teach_from_initial_pose(actor.pose("standing", 0.0)["markers_mm"])
