"""Streaming export for long sessions: the skeleton goes to TRC / CSM frame by frame while the
session runs, the complete file appears only at finish(), and a full disk is reported while the
pipeline keeps running."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import irmocap
from test_mocap_session import FRAMES, actor_session  # noqa: F401  (the rendered actor fixture)
from tiny_disk import export_on_tiny_disk, needs_unshare



@pytest.mark.parametrize("fmt, reader", [("trc", irmocap.read_trc), ("csm", irmocap.read_csm)])
def test_the_skeleton_streams_to_a_file_as_the_session_runs(actor_session, tmp_path, fmt, reader):  # noqa: F811
    folder, _, _ = actor_session
    path = tmp_path / f"take.{fmt}"
    export = irmocap.TrajectoryExport(path, fmt, rate_hz=60.0)
    joints, partial_sizes = [], []
    with irmocap.Session(source=f"replay:{folder / 'rec'}", models=folder / "models.toml",
                         mocap=folder / "actor.mocap") as s:
        s.add_module(export)
        for fc in s:
            joints.append(fc.skeleton.positions_mm)
            partial = Path(export.status["partial_path"])
            partial_sizes.append(partial.stat().st_size if partial.exists() else 0)
            assert not path.exists()  # never a half-written output file
    export.finish()
    status = export.status
    assert status["finished"] and status["frames_written"] == FRAMES and status["frames_dropped"] == 0
    assert partial_sizes[-1] > partial_sizes[len(partial_sizes) // 2] > 0  # written as it went
    assert not Path(status["partial_path"]).exists()
    back = reader(path)
    assert back["labels"] == list(irmocap.JOINT_NAMES) and back["rate_hz"] == 60.0
    np.testing.assert_allclose(back["positions_mm"], np.stack(joints), atol=5e-6, equal_nan=True)


def test_refuses_an_existing_file_and_a_bad_format(tmp_path):
    (tmp_path / "take.trc").write_text("x")
    with pytest.raises(irmocap.FileError, match="exists"):
        irmocap.TrajectoryExport(tmp_path / "take.trc")
    with pytest.raises(ValueError, match="'trc' or 'csm'"):
        irmocap.TrajectoryExport(tmp_path / "take.bvh", "bvh")


@needs_unshare
def test_a_full_disk_is_reported_and_the_pipeline_keeps_running(actor_session, tmp_path):  # noqa: F811
    folder, _, _ = actor_session
    result, _ = export_on_tiny_disk("trc", folder, tmp_path)
    assert result["frames"] == FRAMES
    status = result["status"]
    assert "No space left on device" in status["error"] and "take.trc.partial" in status["error"], status
    assert status["frames_written"] + status["frames_dropped"] == FRAMES
    assert result["finish_error"] and "take.trc" in result["finish_error"]
    assert "take.trc" not in result["files"]  # no half-written output; the partial file keeps what fit
