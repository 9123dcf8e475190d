"""Masks for static reflections (issue 15, item 4): `irmocap mask` learns them from a recording of
the empty volume, the rig carries them, detection ignores them, `irmocap replay` lists them."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

import irmocap
from irmocap import _core, simulate
from irmocap.cli import main
from irmocap.reconstruction_evaluation import distance_to_mask_px, score_session

from conftest import volume_options


def reflections() -> irmocap.SyntheticOptions:
    """Every static reflection the simulator places: glints, strobe rings of other cameras, hot pixels."""
    return irmocap.SyntheticOptions(glints_per_camera=6, strobes_per_camera=2, hot_pixels_per_camera=10,
                                    drop_probability=0.02, seed=9)


def walking_rig() -> irmocap.Rig:
    return simulate.thesis_rig(2, target_mm=simulate.walking_target_mm(simulate.walking_scene()))


def render_empty_volume(folder, rig, options, frames: int = 40):
    _core.render_session(str(folder), rig, np.full((frames, 1, 3), np.nan), 100.0, options)
    return folder


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args], prog_name="irmocap")


def rect_contains(rects: np.ndarray, x: float, y: float) -> bool:
    x, y = round(x), round(y)
    return bool(np.any((rects[:, 0] <= x) & (x <= rects[:, 2]) & (rects[:, 1] <= y) & (y <= rects[:, 3])))


@pytest.fixture(scope="module")
def learnt(tmp_path_factory):
    """An empty-volume recording, the rig `irmocap mask` wrote from it, and its output."""
    folder = tmp_path_factory.mktemp("mask")
    rig = walking_rig()
    empty = render_empty_volume(folder / "empty", rig, reflections())
    result = run("mask", empty, "--out", folder / "rig.toml")
    assert result.exit_code == 0, result.output
    return folder, empty, irmocap.Rig.load(folder / "rig.toml"), result.output


def test_the_mask_covers_every_reflection_the_simulator_placed(learnt):
    folder, empty, rig, output = learnt
    truth = simulate.load_truth(empty)
    glints = truth.blobs[(truth.blobs["marker"] == -1) & (truth.blobs["frame"] == 0)]
    assert len(glints) == 2 * (6 + 2)
    for g in glints:
        assert rect_contains(rig[int(g["camera"])].mask, g["u_px"], g["v_px"]), g
    for c in range(len(rig)):
        assert 0 < rig[c].masked_pixels < 0.01 * 640 * 480
    assert "40 of 40 frames empty" in output


def test_a_walk_replayed_with_the_mask_keeps_every_marker_and_loses_the_reflections(learnt, tmp_path):
    _, _, masked_rig, _ = learnt
    walk = simulate.render_walking_session(tmp_path / "walk", rig=walking_rig(), options=reflections(), max_frames=80)
    masked_rig.save(tmp_path / "masked.toml")
    plain = score_session(walk, volume_options())
    masked = score_session(walk, volume_options(), rig=str(tmp_path / "masked.toml"))
    # The mask hides no marker, beyond those whose disc lies on a masked reflection in a camera
    # (as the reflection itself hides them).
    truth = simulate.load_truth(walk)
    visible = truth.blobs[(truth.blobs["marker"] >= 0) & (truth.blobs["state"] == simulate.BLOB_STATES.index("visible"))]
    on_mask = set()
    for c in range(len(masked_rig)):
        v = visible[visible["camera"] == c]
        near = distance_to_mask_px(masked_rig[c].mask, v["u_px"], v["v_px"]) <= v["radius_px"] + 1.0
        on_mask |= {(int(b["frame"]), int(b["marker"])) for b in v[near]}
    print(f"separable found: {plain.separable_found} unmasked, {masked.separable_found} masked; {len(on_mask)} on the mask")
    assert masked.separable_recall >= 0.99
    assert len(on_mask) < 0.03 * plain.separable  # 0.5 % of each image is masked, where markers pass often
    assert masked.separable_found >= plain.separable_found - len(on_mask)
    # The strobes and glints make ghost candidates unmasked, none masked (the walk's own ghosts remain).
    assert masked.ghosts < plain.ghosts
    assert masked.ghosts_unflagged == masked.ghosts_unflagged_undetectable

    # 2D: with the mask no blob lies on a reflection.
    glints = truth.blobs[(truth.blobs["marker"] == -1) & (truth.blobs["frame"] == 0)]
    detector = irmocap.BlobDetector()
    detector.mask = masked_rig[0].mask
    with _core.Session(source=f"replay:{walk}") as session:
        for fc in session:
            image = fc.image(0)
            blobs = detector.detect(image)["pixel"]
            for g in glints[glints["camera"] == 0]:
                assert np.all(np.hypot(blobs[:, 0] - g["u_px"], blobs[:, 1] - g["v_px"]) > g["radius_px"]), fc.index
            if fc.index >= 5:
                break


def test_replay_lists_the_masks(learnt):
    folder, empty, _, _ = learnt
    result = run("replay", empty, "--rig", folder / "rig.toml")
    assert result.exit_code == 0, result.output
    assert "mask of cam0" in result.output and "rectangles" in result.output
    result = run("replay", empty)
    assert "none (irmocap mask" in result.output


def test_mask_adds_to_a_given_rig_and_refuses_to_overwrite(learnt, tmp_path):
    folder, empty, _, _ = learnt
    walking_rig().save(tmp_path / "studio.toml")
    assert run("mask", empty, "--rig", tmp_path / "studio.toml", "--out", tmp_path / "studio.toml").exit_code == 1
    result = run("mask", empty, "--rig", tmp_path / "studio.toml", "--out", tmp_path / "studio.toml", "--overwrite")
    assert result.exit_code == 0, result.output
    assert len(irmocap.Rig.load(tmp_path / "studio.toml")[1].mask) > 0
    other = irmocap.Rig([irmocap.Camera("elsewhere", irmocap.CameraModel(640, 480, 620.0, 620.0, 319.5, 239.5),
                                        np.eye(3), [0.0, 0.0, 0.0])])
    other.save(tmp_path / "other.toml")
    result = run("mask", empty, "--rig", tmp_path / "other.toml", "--out", tmp_path / "o2.toml")
    assert result.exit_code == 1 and "no camera 'cam0'" in result.output


def test_mask_on_a_folder_that_is_not_a_session_or_holds_no_empty_frames_says_so(tmp_path):
    (tmp_path / "notes").mkdir()
    result = run("mask", tmp_path / "notes", "--out", tmp_path / "rig.toml")
    assert result.exit_code == 1
    assert "notes is a folder without session.toml" in " ".join(result.output.split())
    walk = simulate.render_walking_session(tmp_path / "walk", rig=walking_rig(), options=reflections(), max_frames=30)
    result = run("mask", walk, "--out", tmp_path / "rig.toml")
    assert result.exit_code == 1
    assert "only 0 of 30 frames show the empty volume" in result.output
    assert "Record a few seconds" in result.output
    assert not (tmp_path / "rig.toml").exists()


def test_a_camera_mask_is_checked_against_its_image():
    camera = walking_rig()[0]
    camera.mask = [[0, 0, 10, 10]]
    assert camera.masked_pixels == 121
    with pytest.raises(ValueError, match="mask rectangle #0"):
        camera.mask = [[600, 0, 640, 10]]
    with pytest.raises(ValueError, match="\\(N, 4\\)"):
        camera.mask = [[1, 2, 3]]
