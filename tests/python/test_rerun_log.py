"""`irmocap replay --rerun out.rrd` (issue 7): the session as a Rerun recording, read back with
rerun-sdk's own RRD reader -- every frame's skeleton, markers and models, the cameras -- and the
bad-input paths (file exists, no folder, wrong name, rerun-sdk missing, a session that fails)."""

from __future__ import annotations

import shutil
import sys

import numpy as np
import pytest
from click.testing import CliRunner

import irmocap
from irmocap.cli import main
from test_mocap_session import FRAMES, actor_session  # noqa: F401  (the rendered actor fixture)

rerun = pytest.importorskip("rerun", reason="rerun-sdk is not installed (pip install 'irmocap[rerun]')")
from rerun.chunk import RrdReader  # noqa: E402


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args], prog_name="irmocap", catch_exceptions=False)


def actor_args(folder):
    return ["--models", folder / "models.toml", "--mocap", folder / "actor.mocap"]


def read_entity(path, entity: str, component: str) -> dict[int, list]:
    """{frame: the component's value} of one entity, over every chunk of the file."""
    values: dict[int, list] = {}
    for chunk in RrdReader(path).stream():
        if str(chunk.entity_path) != entity:
            continue
        batch = chunk.to_record_batch()
        if component not in batch.schema.names:
            continue
        frames = batch.column("frame").to_pylist() if "frame" in batch.schema.names else [None] * batch.num_rows
        for frame, value in zip(frames, batch.column(component).to_pylist()):
            values[frame] = value
    return values


def entities(path) -> set[str]:
    return {str(chunk.entity_path) for chunk in RrdReader(path).stream()}


def test_replay_writes_every_frame_into_a_recording_rerun_reads(actor_session, tmp_path):  # noqa: F811
    folder, _, _ = actor_session
    out = tmp_path / "walk.rrd"
    result = run("replay", folder / "rec", *actor_args(folder), "--rerun", out)
    assert result.exit_code == 0, result.output
    assert f"Rerun recording of {FRAMES} frames" in result.output
    assert out.exists() and not (tmp_path / "walk.rrd.partial").exists()
    assert {"/world/cameras/cam0", "/world/cameras/cam1", "/world/cameras/cam0/blobs", "/world/markers",
            "/world/models/head/axes", "/world/models/vest/markers", "/world/skeleton/joints",
            "/world/skeleton/bones", "/stats/pipeline_ms"} <= entities(out)

    # The skeleton of every frame, as the session computes it (float32 in the file).
    joints = read_entity(out, "/world/skeleton/joints", "Points3D:positions")
    labels = read_entity(out, "/world/skeleton/joints", "Points3D:labels")
    assert sorted(joints) == list(range(FRAMES))
    markers = read_entity(out, "/world/markers", "Points3D:positions")
    with irmocap.Session(source=f"replay:{folder / 'rec'}", models=folder / "models.toml",
                         mocap=folder / "actor.mocap") as s:
        for fc in s:
            positions = np.asarray(fc.skeleton.positions_mm)
            known = np.isfinite(positions).all(axis=1)
            np.testing.assert_allclose(np.asarray(joints[fc.index]), positions[known], atol=1e-3)
            assert labels[fc.index] == [n for n, k in zip(irmocap.JOINT_NAMES, known) if k]
            np.testing.assert_allclose(np.asarray(markers[fc.index]),
                                       np.asarray(fc.reconstruction["positions"]).reshape(-1, 3), atol=1e-3)
    # The cameras: a pinhole of the rig's image size, placed at the camera centre.
    resolution = read_entity(out, "/world/cameras/cam0", "Pinhole:resolution")
    assert list(resolution.values())[0] == [[640.0, 480.0]]
    translation = read_entity(out, "/world/cameras/cam1", "Transform3D:translation")
    rig = irmocap.Rig.load(str(folder / "rec" / "rig.toml"))
    np.testing.assert_allclose(list(translation.values())[0][0], np.asarray(rig[1].center), atol=1e-2)


def test_camera_images_only_when_asked(actor_session, tmp_path):  # noqa: F811
    folder, _, _ = actor_session
    out = tmp_path / "images.rrd"
    assert run("replay", folder / "rec", "--frames", 3, "--rerun", out, "--rerun-images").exit_code == 0
    images = read_entity(out, "/world/cameras/cam1/image", "Image:format")
    assert sorted(images) == [0, 1, 2]
    plain = tmp_path / "plain.rrd"
    assert run("replay", folder / "rec", "--frames", 3, "--rerun", plain).exit_code == 0
    assert "/world/cameras/cam0/image" not in entities(plain) and "/world/cameras/cam0/blobs" in entities(plain)


def test_replay_rerun_bad_input(actor_session, tmp_path, monkeypatch):  # noqa: F811
    folder, _, _ = actor_session
    rec = folder / "rec"
    out = tmp_path / "take.rrd"
    out.write_bytes(b"keep me")
    exists = run("replay", rec, "--frames", 2, "--rerun", out)
    assert exists.exit_code == 1 and "exists" in exists.output and "--overwrite" in exists.output
    assert out.read_bytes() == b"keep me"
    assert run("replay", rec, "--frames", 2, "--rerun", out, "--overwrite").exit_code == 0
    assert out.read_bytes() != b"keep me"

    no_folder = run("replay", rec, "--frames", 2, "--rerun", tmp_path / "nowhere" / "x.rrd")
    assert no_folder.exit_code == 1 and "does not exist: create the folder first" in no_folder.output
    wrong_name = run("replay", rec, "--frames", 2, "--rerun", tmp_path / "x.txt")
    assert wrong_name.exit_code == 1 and "ends in .rrd" in wrong_name.output
    images_alone = run("replay", rec, "--rerun-images")
    assert images_alone.exit_code == 2 and "--rerun-images needs --rerun" in images_alone.output

    # A session that fails half-way (a damaged image) leaves no recording behind.
    broken = tmp_path / "broken"
    shutil.copytree(rec, broken)
    (broken / "cam0" / "000005.png").write_bytes(b"not a png")
    failed = run("replay", broken, "--rerun", tmp_path / "broken.rrd")
    assert failed.exit_code == 1 and "000005.png" in failed.output
    assert not (tmp_path / "broken.rrd").exists() and not (tmp_path / "broken.rrd.partial").exists()

    # Without rerun-sdk: one sentence that says how to install it.
    monkeypatch.setitem(sys.modules, "rerun", None)
    missing = run("replay", rec, "--frames", 2, "--rerun", tmp_path / "m.rrd")
    assert missing.exit_code == 1 and "pip install 'irmocap[rerun]'" in missing.output
