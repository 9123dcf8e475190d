"""`irmocap calibrate ...` on rendered sessions: help, normal runs, and every bad-input path with
its message and exit code."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import irmocap
from irmocap.cli import main
from test_intrinsics import BOARD, TRUTH, varied_poses

VOLUME = (900.0, 900.0, 600.0)


def run(*args: str):
    return CliRunner().invoke(main, [str(a) for a in args], prog_name="irmocap", catch_exceptions=False)


@pytest.fixture(scope="module")
def sessions(tmp_path_factory):
    root = tmp_path_factory.mktemp("cli_calibrate")
    rig = irmocap.ring_rig(3)
    _, wand = irmocap.simulate_wand_session(rig, volume_half_size_mm=VOLUME, num_frames=200, seed=8)
    irmocap.render_session(root / "wand", rig, wand, 100.0)
    lframe = np.repeat(irmocap.lframe_markers(irmocap.LFrameSpec(marker_height_mm=7.0))[None], 20, axis=0)
    irmocap.render_session(root / "lframe", rig, lframe, 100.0)
    return root, rig


def test_every_command_explains_itself_with_an_example():
    for command in ([], ["calibrate"], ["calibrate", "intrinsics"], ["calibrate", "wand"], ["calibrate", "floor"],
                    ["calibrate", "check"]):
        result = run(*command, "--help")
        assert result.exit_code == 0
        assert "Example" in result.output, command
    assert "--wand-mm" in run("calibrate", "wand", "--help").output


def test_the_installed_command_runs():
    script = Path(sys.executable).parent / "irmocap"
    out = subprocess.run([str(script), "calibrate", "--help"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and "intrinsics" in out.stdout


def test_wand_then_floor_then_check(sessions, tmp_path):
    root, truth = sessions
    rig_path = tmp_path / "rig.toml"
    result = run("calibrate", "wand", root / "wand", "--wand-mm", 500, "--out", rig_path)
    assert result.exit_code == 0, result.output
    assert "calibration: good" in result.output and "cam2" in result.output
    report = json.loads((tmp_path / "rig.report.json").read_text())
    assert report["status"] == "good"
    assert (tmp_path / "rig.coverage.png").exists()
    # How well each pose is determined, jointly with the others' (the report's expected errors).
    assert "poses, expected error relative to the rig: cam0" in result.output
    for camera in report["cameras"]:
        assert camera["pose"]["determined"] is True
        assert 0 < camera["pose"]["expected_error"]["centre_mm"] < 0.5, camera["name"]
        assert 0 < camera["pose"]["expected_error"]["rotation_deg"] < 0.025, camera["name"]

    again = run("calibrate", "wand", root / "wand", "--wand-mm", 500, "--out", rig_path)
    assert again.exit_code == 1 and "exists" in again.output and "--overwrite" in again.output

    result = run("calibrate", "floor", root / "lframe", "--rig", rig_path, "--marker-height-mm", 7)
    assert result.exit_code == 0, result.output
    aligned = irmocap.Rig.load(rig_path)
    for true_camera, camera in zip(truth.cameras, aligned.cameras):
        assert np.linalg.norm(true_camera.center - camera.center) < 1.0

    result = run("calibrate", "check", root / "wand", "--rig", rig_path, "--wand-mm", 500)
    assert result.exit_code == 0, result.output
    assert "the rig is fine" in result.output and "+X +Y high" in result.output
    # The same rig 1 % too large: drifted, exit code 3.
    stretched = irmocap.Rig([irmocap.Camera(c.name, c.model, c.rotation, 1.01 * np.asarray(c.translation))
                             for c in aligned.cameras])
    stretched.save(tmp_path / "stretched.toml")
    result = run("calibrate", "check", root / "wand", "--rig", tmp_path / "stretched.toml", "--wand-mm", 500)
    assert result.exit_code == 3, result.output
    assert "recalibrate" in result.output


def test_intrinsics_writes_the_camera_into_the_rig(tmp_path):
    folder = tmp_path / "boards"
    folder.mkdir()
    for i, pose in enumerate(varied_poses(12, seed=5)):
        irmocap.write_grey_image(folder / f"{i:02d}.png", irmocap.render_board_image(TRUTH, pose, BOARD, seed=i))
    rig_path = tmp_path / "rig.toml"
    result = run("calibrate", "intrinsics", folder, "--board", "9x6", "--square-mm", 25, "--rig", rig_path,
                 "--camera", "cam0")
    assert result.exit_code == 0, result.output
    model = irmocap.Rig.load(rig_path).cameras[0].model
    assert abs(model.fx / TRUTH.fx - 1) < 0.002

    # Calibrated again into a rig where the camera has a pose and a reflection mask: the new
    # intrinsics replace the old, the pose and the mask stay (the mask was once dropped).
    posed = irmocap.Rig.load(rig_path).cameras[0]
    posed = irmocap.Camera("cam0", posed.model, np.eye(3), np.array([100.0, -20.0, 3000.0]))
    posed.mask = np.array([[10, 20, 40, 60], [300, 200, 310, 215]], dtype=np.int32)
    irmocap.Rig([posed]).save(rig_path)
    again = run("calibrate", "intrinsics", folder, "--board", "9x6", "--square-mm", 25, "--rig", rig_path,
                "--camera", "cam0")
    assert again.exit_code == 0, again.output
    kept = irmocap.Rig.load(rig_path).cameras[0]
    assert np.array_equal(kept.mask, posed.mask), kept.mask
    assert np.allclose(kept.translation, [100.0, -20.0, 3000.0]) and kept.intrinsics_source == "board"

    # A mask drawn for a larger image than the boards show does not fit: refused, the rig unchanged.
    wide = irmocap.CameraModel(2 * TRUTH.width, 2 * TRUTH.height, 1000.0, 1000.0, TRUTH.width, TRUTH.height)
    other = irmocap.Camera("cam0", wide, np.eye(3), np.zeros(3))
    other.mask = np.array([[TRUTH.width + 5, 0, TRUTH.width + 20, 10]], dtype=np.int32)
    irmocap.Rig([other]).save(rig_path)
    before = rig_path.read_bytes()
    refused = run("calibrate", "intrinsics", folder, "--board", "9x6", "--square-mm", 25, "--rig", rig_path,
                  "--camera", "cam0")
    assert refused.exit_code == 1 and "mask" in refused.output and "not changed" in refused.output, refused.output
    assert rig_path.read_bytes() == before


def test_bad_input_gets_one_clear_line_and_a_nonzero_exit(sessions, tmp_path):
    root, _ = sessions
    missing = run("calibrate", "wand", tmp_path / "nowhere", "--wand-mm", 500, "--out", tmp_path / "r.toml")
    assert missing.exit_code == 1 and "nowhere" in missing.output
    assert "Traceback" not in missing.output
    negative = run("calibrate", "wand", root / "wand", "--wand-mm", -5, "--out", tmp_path / "r.toml")
    assert negative.exit_code == 2 and "must be > 0" in negative.output
    both = run("calibrate", "wand", root / "wand", "--wand-mm", 500, "--single-marker", "--out", tmp_path / "r.toml")
    assert both.exit_code == 2 and "either --wand-mm" in both.output
    board = run("calibrate", "intrinsics", tmp_path, "--board", "nine", "--rig", tmp_path / "r.toml", "--camera", "c")
    assert board.exit_code == 2 and "COLSxROWS" in board.output
    empty = run("calibrate", "intrinsics", tmp_path, "--rig", tmp_path / "r.toml", "--camera", "c")
    assert empty.exit_code == 1
    no_rig = run("calibrate", "floor", root / "lframe", "--rig", tmp_path / "none.toml")
    assert no_rig.exit_code == 1 and "none.toml" in no_rig.output
    # A session that is not an L-frame: the wand session has two markers per camera.
    not_lframe = run("calibrate", "floor", root / "wand", "--rig", root / "wand" / "rig.toml")
    assert not_lframe.exit_code == 1 and "floor could not be set" in not_lframe.output


def test_wand_refines_the_intrinsics_that_did_not_come_from_a_board(sessions, tmp_path):
    """`--intrinsics auto` (the default): cam0's intrinsics came from `calibrate intrinsics` and are kept;
    cam1's and cam2's are the lenses' nominal focal lengths (10 % off) and are refined; the rig records
    where each came from and the report says per camera what was refined."""
    import shutil

    root, truth = sessions
    session = tmp_path / "wand"
    shutil.copytree(root / "wand", session)
    cameras = []
    for i, c in enumerate(truth.cameras):
        m = c.model
        factor = [1.0, 1.1, 0.9][i]
        camera = irmocap.Camera(c.name, irmocap.CameraModel(m.width, m.height, m.fx * factor, m.fy * factor, m.cx, m.cy),
                                c.rotation, c.translation)
        if i == 0:
            camera.intrinsics_source = "board"
        cameras.append(camera)
    irmocap.Rig(cameras).save(session / "rig.toml")
    assert 'intrinsics_from = "board"' in (session / "rig.toml").read_text()

    rig_path = tmp_path / "rig.toml"
    result = run("calibrate", "wand", session, "--wand-mm", 500, "--out", rig_path)
    assert result.exit_code == 0, result.output
    assert "held (board)" in result.output and "refined: f" in result.output
    rig = irmocap.Rig.load(rig_path)
    assert [c.intrinsics_source for c in rig.cameras] == ["board", "wand", "wand"]
    assert rig.cameras[0].model.fx == truth.cameras[0].model.fx
    for true_camera, camera in zip(truth.cameras, rig.cameras):
        assert abs(camera.model.fx / true_camera.model.fx - 1) < 0.005, camera.name
    report = json.loads((tmp_path / "rig.report.json").read_text())
    refined = {c["name"]: c["intrinsics"] for c in report["cameras"]}
    assert refined["cam0"]["refined"] is False and refined["cam0"]["source"] == "board"
    assert refined["cam1"]["refined"] is True and "principal point" in refined["cam1"]["parameters"]
    assert refined["cam1"]["sd"]["fx_px"] > 0 and abs(refined["cam1"]["focal_change_percent"] + 9.1) < 0.5

    # Held, the same nominal intrinsics do not fit; a bad mode is a usage error.
    held = run("calibrate", "wand", session, "--wand-mm", 500, "--out", tmp_path / "held.toml", "--intrinsics", "fixed")
    assert "calibration: good" not in held.output
    bogus = run("calibrate", "wand", session, "--wand-mm", 500, "--out", tmp_path / "b.toml", "--intrinsics", "some")
    assert bogus.exit_code == 2 and "--intrinsics" in bogus.output
