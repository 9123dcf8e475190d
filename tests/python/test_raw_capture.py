"""The RAW capture in a running session: the thesis' layout, the memory-budget capacity, and a
full disk during the export (a tiny tmpfs in a private mount namespace): the pipeline keeps
running, the error is reported, the records are kept and written elsewhere."""

from __future__ import annotations

import pytest

import irmocap
from test_mocap_session import FRAMES, actor_session  # noqa: F401  (the rendered actor fixture)
from tiny_disk import export_on_tiny_disk, needs_unshare



def test_captures_records_while_the_session_runs(actor_session, tmp_path) -> None:  # noqa: F811
    folder, _, _ = actor_session
    capture = irmocap.RawCapture(memory_budget_bytes=1 << 20)
    assert capture.capacity == irmocap.raw_capacity(1 << 20) > 1000
    with pytest.raises(ValueError, match="1 to"):
        capture.start(tmp_path / "too_many.raw", capture.capacity + 1)
    with irmocap.Session(source=f"replay:{folder / 'rec'}", models=folder / "models.toml",
                         mocap=folder / "actor.mocap") as s:
        s.add_module(capture)
        capture.start(tmp_path / "take.raw", 20, rate_hz=60.0)
        frames = sum(1 for _ in s)
    assert frames == FRAMES
    assert capture.wait(10.0)
    status = capture.status
    assert status["state"] == "written" and status["captured"] == 20, status
    records = irmocap.read_raw(tmp_path / "take.raw")
    assert records.shape == (20, 20, 3)
    lines = (tmp_path / "take.raw").read_text().splitlines()
    data = [l for l in lines if not l.startswith("#")]
    assert data[0] == "20" and len(data) == 1 + 20 * 20


@needs_unshare
def test_a_full_disk_during_the_export_is_reported_and_nothing_is_lost(actor_session, tmp_path) -> None:  # noqa: F811
    folder, _, _ = actor_session
    result, elsewhere = export_on_tiny_disk("raw", folder, tmp_path)
    assert result["frames"] == FRAMES  # the pipeline kept running
    failed = result["status"]
    assert failed["state"] == "failed"
    assert "No space left on device" in failed["error"] and "kept in memory" in failed["error"], failed
    assert result["files"] == []  # no half-written file left behind
    assert result["after"]["state"] == "written"
    assert irmocap.read_raw(elsewhere).shape == (30, 20, 3)
