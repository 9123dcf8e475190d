"""`irmocap record` and irmocap.Recording: recording simulator data while tracking, replayed frame
for frame; every bad-input path with its message and exit code; a full disk (tiny tmpfs in a private
mount namespace) stops the recording cleanly with what was written kept."""

from __future__ import annotations

import hashlib
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

import irmocap
from irmocap.cli import main


def run(*args: str):
    return CliRunner().invoke(main, [str(a) for a in args], prog_name="irmocap", catch_exceptions=False)


def frame_hashes(folder: Path, limit: int | None = None) -> list[list[str]]:
    hashes = []
    with irmocap.Session(source=f"replay:{folder}") as s:
        for fc in s:
            hashes.append([hashlib.sha1(image.tobytes()).hexdigest() for image in fc.images])
            if limit is not None and len(hashes) == limit:
                break
    return hashes


def test_help_explains_every_option():
    result = run("record", "--help")
    assert result.exit_code == 0
    for text in ("--source", "replay:<session folder>", "v4l2:/dev/video0", "--out", "--frames", "--seconds",
                 "--format", "[png|ffv1]", "--overwrite", "dropped.csv", "Examples:"):
        assert text in result.output, text
    assert "irmocap record" in run("--help").output


@pytest.mark.parametrize("storage", ["png", "ffv1"])
def test_records_simulator_data_frame_identical(small_session, tmp_path, storage):
    out = tmp_path / f"copy_{storage}"
    result = run("record", "--source", f"replay:{small_session}", "--out", out, "--frames", 25, "--format", storage)
    assert result.exit_code == 0, result.output
    assert "frames recorded" in result.output and "25" in result.output
    info = irmocap.Session(source=f"replay:{out}")
    assert info.frame_count == 25
    assert frame_hashes(out) == frame_hashes(small_session, limit=25)
    assert not (out / "dropped.csv").exists()
    assert not Path(f"{out}.partial").exists()
    # The timestamps are the source's.
    assert (out / "frames.csv").read_text().splitlines()[:26] == (small_session / "frames.csv").read_text().splitlines()[:26]


def test_records_the_simulator_directly_for_seconds(tmp_path):
    out = tmp_path / "sim"
    result = run("record", "--source", "synthetic:cameras=2,width=160,height=120,fps=50,frames=100", "--out", out,
                 "--seconds", 0.2)
    assert result.exit_code == 0, result.output
    assert irmocap.Session(source=f"replay:{out}").frame_count == 10  # 0.2 s at 50 frames/s


def test_the_python_recording_records_while_iterating(small_session, tmp_path):
    rec = irmocap.Recording(tmp_path / "py", frames=8, wait_when_full=True)
    seen = 0
    with irmocap.Session(source=f"replay:{small_session}") as s:
        s.add_module(rec)
        for fc in s:
            seen += 1
            # The pipeline (and the recording in it) runs ahead of this loop: done may come true
            # while the loop has seen only 7 of the 8 recorded frames.
            if rec.done and seen >= 8:
                break
    status = rec.finish()
    assert status["written"] == 8 and status["finished"] and not status["stopped_early"]
    assert status["dropped"] == 0 and seen >= 8
    assert frame_hashes(tmp_path / "py") == frame_hashes(small_session, limit=8)
    with pytest.raises(ValueError, match="storage must be 'png' or 'ffv1'"):
        irmocap.Recording(tmp_path / "bad", storage="avi")


def test_bad_input_is_explained_with_the_right_exit_code(small_session, tmp_path):
    missing = run("record", "--source", f"replay:{tmp_path / 'nowhere'}", "--out", tmp_path / "o")
    assert missing.exit_code == 2
    assert "no such session folder" in missing.output
    not_session = run("record", "--source", tmp_path, "--out", tmp_path / "o")
    assert not_session.exit_code == 2 and "not a session folder (it has no session.toml)" in not_session.output
    unknown = run("record", "--source", "rtsp://camera", "--out", tmp_path / "o")
    assert unknown.exit_code == 2 and "unknown source" in unknown.output

    exists = tmp_path / "exists"
    exists.mkdir()
    refused = run("record", "--source", f"replay:{small_session}", "--out", exists, "--frames", 2)
    assert refused.exit_code == 1
    assert "exists: choose another --out or pass --overwrite" in refused.output
    replaced = run("record", "--source", f"replay:{small_session}", "--out", exists, "--frames", 2, "--overwrite")
    assert replaced.exit_code == 0, replaced.output
    assert irmocap.Session(source=f"replay:{exists}").frame_count == 2

    for args, text in ((["--frames", "0"], "--frames"), (["--format", "gif"], "--format"),
                       (["--seconds", "-1"], "--seconds"), (["--png-level", "13"], "--png-level"),
                       (["--frames", "3", "--seconds", "1"], "not both")):
        bad = run("record", "--source", f"replay:{small_session}", "--out", tmp_path / "o2", *args)
        assert bad.exit_code == 2, (args, bad.output)
        assert text in bad.output, (args, bad.output)
    assert not (tmp_path / "o2").exists()

    bad_key = run("record", "--source", "synthetic:colour=1", "--out", tmp_path / "o3")
    assert bad_key.exit_code == 1 and "unknown key 'colour'" in bad_key.output


def test_a_missing_camera_says_what_to_check(tmp_path):
    result = run("record", "--source", "v4l2:/dev/video_irmocap_test_missing", "--out", tmp_path / "cam")
    assert result.exit_code == 1
    assert ("no V4L2 device /dev/video_irmocap_test_missing: No such file or directory (ls /dev/video*; is the "
            "camera plugged in / the driver loaded?)") in result.output
    assert not (tmp_path / "cam").exists() and not (tmp_path / "cam.partial").exists()


@pytest.mark.skipif(shutil.which("unshare") is None, reason="needs util-linux unshare")
def test_a_full_disk_stops_the_recording_and_keeps_what_was_written(small_session, tmp_path):
    tiny = tmp_path / "tiny"
    tiny.mkdir()
    out = tiny / "take"
    # 40 frames of 2 VGA images (~40 KB per PNG here) cannot fit into 1 MiB.
    command = (f"from irmocap.cli import main; main(['record', '--source', 'replay:{small_session}', "
               f"'--out', '{out}', '--frames', '40'])")
    script = f"mount -t tmpfs -o size=1m tmpfs {tiny} && {sys.executable} -c \"{command}\"; echo exit=$?; " \
             f"cp -r {out} {tmp_path / 'kept'} 2>/dev/null; echo listing:; ls {tiny}"
    done = subprocess.run(["unshare", "-m", "sh", "-c", script], capture_output=True, text=True, timeout=120)
    output = done.stdout + done.stderr
    if "mount: " in output and "permission denied" in output.lower():
        pytest.skip("cannot mount a tmpfs in a private mount namespace here")
    assert "exit=1" in output, output[-3000:]
    assert "the recording stopped early" in output and "No space left on device" in output, output[-3000:]
    kept = tmp_path / "kept"
    assert (kept / "session.toml").exists(), output[-3000:]
    written = irmocap.Session(source=f"replay:{kept}").frame_count
    assert 0 < written < 40
    assert "stopped = " in (kept / "session.toml").read_text()
    assert "No space left on device" in (kept / "session.toml").read_text()
    assert frame_hashes(kept) == frame_hashes(small_session, limit=written)
    assert done.stdout.split("listing:")[1].split() == ["take"]  # nothing half-written left behind
