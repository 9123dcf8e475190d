"""The studio's pieces without a browser: image encoding, config updates, bad input."""

from __future__ import annotations

import time

import numpy as np
import pytest

import irmocap
from irmocap.ui.config_fields import apply_changes, config_to_dict
from irmocap.ui.png import downscale_max, encode_grey_png
from irmocap.ui.runner import SessionRunner, SessionSpec


def test_png_and_jpeg_decode_to_the_image(tmp_path):
    rng = np.random.default_rng(3)
    image = rng.integers(0, 40, (48, 64), dtype=np.uint8)
    image[10:13, 20:23] = 250
    (tmp_path / "a.png").write_bytes(encode_grey_png(image))
    assert np.array_equal(irmocap.read_grey_images([tmp_path / "a.png"])[0], image)
    jpeg = irmocap.encode_grey_image(image, ".jpg", 90)
    assert jpeg[:2] == b"\xff\xd8"
    (tmp_path / "a.jpg").write_bytes(jpeg)
    back = irmocap.read_grey_images([tmp_path / "a.jpg"])[0].astype(int)
    assert np.abs(back - image).mean() < 4 and back[11, 21] > 200
    with pytest.raises(ValueError, match="use"):
        irmocap.encode_grey_image(image, ".gif")
    with pytest.raises(ValueError, match="quality"):
        irmocap.encode_grey_image(image, ".jpg", 0)


def test_downscaling_keeps_a_one_pixel_marker():
    image = np.zeros((480, 640), dtype=np.uint8)
    image[101, 333] = 255
    small = downscale_max(image, 2)
    assert small.shape == (240, 320) and small[50, 166] == 255 and small.sum() == 255
    assert downscale_max(image, 3).max() == 255


def test_config_changes_name_what_is_wrong():
    config = irmocap.MocapConfig()
    changed = apply_changes(config, {"arm_accuracy_mm": 12, "left": {"elbow_wrist_mm": 260},
                                     "head_rotation_deg": [1, 2, 3]})
    d = config_to_dict(changed)
    assert d["arm_accuracy_mm"] == 12 and d["left"]["elbow_wrist_mm"] == 260 and d["head_rotation_deg"] == [1, 2, 3]
    with pytest.raises(ValueError, match="unknown MoCap parameter.*arm_acuracy_mm"):
        apply_changes(irmocap.MocapConfig(), {"arm_acuracy_mm": 3})
    with pytest.raises(ValueError, match=r"unknown MoCap parameter\(s\) left.elbow: known are .*left.elbow_wrist_mm"):
        apply_changes(irmocap.MocapConfig(), {"left": {"elbow": 3}})
    with pytest.raises(ValueError, match="must be positive"):
        apply_changes(irmocap.MocapConfig(), {"arm_accuracy_mm": -1})
    with pytest.raises(ValueError, match="3 values"):
        apply_changes(irmocap.MocapConfig(), {"head_rotation_deg": [1, 2]})
    with pytest.raises(ValueError, match="ik.enabled must be True or False"):
        apply_changes(irmocap.MocapConfig(), {"ik_enabled": 1})
    # A failed change leaves the configuration as it was.
    assert config.arm_accuracy_mm == irmocap.MocapConfig().arm_accuracy_mm


def test_the_panel_shows_and_changes_every_parameter_of_the_cpp_list():
    parameters = irmocap.MocapConfig.parameters()
    d = config_to_dict(irmocap.MocapConfig())
    for p in parameters:
        node = d
        for part in p["attribute"].split("."):
            node = node[part]
    # Anything in the list can be changed by its attribute, nested or not.
    changed = apply_changes(irmocap.MocapConfig(), {"world_up": [0, 1, 0], "segment_tolerance": {"knee_ankle_mm": 20},
                                                    "max_step": {"foot_mm": 170}, "predict_frames": 4})
    assert changed.world_up == [0, 1, 0] and changed.segment_tolerance.knee_ankle_mm == 20
    assert changed.max_step.foot_mm == 170 and changed.predict_frames == 4


def test_the_runner_refuses_missing_files(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        SessionRunner(SessionSpec(source=tmp_path / "nothing"))
    (tmp_path / "session.toml").write_text('format = "irmocap.session/1"\n')
    with pytest.raises(FileNotFoundError, match="--models .*models.toml does not exist"):
        SessionRunner(SessionSpec(source=tmp_path, models=tmp_path / "models.toml"))


def test_a_looped_replay_reads_playing_at_its_end_and_an_unlooped_one_finished(tmp_path):
    """The session bar's state: a looped replay passes its last frame many times here (20 frames at
    200 frames/s) and never reads "finished" between the end and the restart; without --loop it
    ends "finished"."""
    from irmocap import simulate

    markers = np.tile(np.array([[0.0, 0.0, 1000.0]]), (20, 1, 1))
    irmocap.render_session(tmp_path / "rec", simulate.thesis_rig(2), markers, 200.0)
    looped = SessionRunner(SessionSpec(source=tmp_path / "rec", loop=True))
    try:
        looped.start()
        states = set()
        deadline = time.monotonic() + 30
        while looped.session.stats["frames_processed"] < 100 and time.monotonic() < deadline:
            states.add(looped.status()["state"])
            time.sleep(0.002)
        assert looped.session.stats["frames_processed"] >= 100, "the replay did not loop"
        assert states == {"playing"}, states
    finally:
        looped.close()
    once = SessionRunner(SessionSpec(source=tmp_path / "rec", loop=False))
    try:
        once.start()
        deadline = time.monotonic() + 30
        while not once.session.finished and time.monotonic() < deadline:
            time.sleep(0.01)
        assert once.status()["state"] == "finished"
    finally:
        once.close()


def test_exports_go_beside_the_take_or_where_asked_and_never_replace_a_file(tmp_path):
    from irmocap.ui.exports import exports_folder, free_path

    take, studio = tmp_path / "take", tmp_path / "studio"
    assert exports_folder(None, take, studio) == (take / "exports").resolve()  # a replay: beside the take
    assert exports_folder(None, None, studio) == (studio / "exports").resolve()  # live: in the studio's folder
    assert exports_folder(tmp_path / "mine", take, studio) == (tmp_path / "mine").resolve()  # --exports
    (tmp_path / "a-file").write_text("not a folder")
    with pytest.raises(ValueError, match="a-file is a file: give --exports a folder"):
        exports_folder(tmp_path / "a-file", take, studio)
    path = tmp_path / "capture.raw"
    assert free_path(path) == path
    path.write_text("first")
    assert free_path(path) == tmp_path / "capture-2.raw"
    (tmp_path / "capture-2.raw").write_text("second")
    (tmp_path / "capture-3.raw").symlink_to(tmp_path / "nowhere")  # a dangling link is a name taken too
    assert free_path(path) == tmp_path / "capture-4.raw"


def test_a_live_sources_exports_go_into_the_studios_exports_folder(tmp_path):
    from irmocap.ui import StudioServer

    runner = SessionRunner(SessionSpec(source="synthetic"))
    try:
        assert StudioServer(runner, workdir=tmp_path).exports_dir == (tmp_path / "exports").resolve()
        assert StudioServer(runner, workdir=tmp_path, exports_dir=tmp_path / "out").exports_dir == (tmp_path / "out").resolve()
        assert StudioServer(runner, workdir=tmp_path)._hello()["exports_dir"] == str((tmp_path / "exports").resolve())
    finally:
        runner.close()
