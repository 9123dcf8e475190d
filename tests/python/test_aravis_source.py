"""Live cameras through Aravis from Python: Session(source="aravis:...") on two fake GigE Vision
cameras in a private network namespace (real GVCP/GVSP over UDP), a camera killed mid-session
(events, frames without it, CameraLostError under on_loss=stop), and `irmocap cameras` listing
the cameras or saying there are none. The C++ tests (tests/cpp/source/aravis_*_test.cc) cover
the 10 s grab, recovery and every failure path in detail."""

from __future__ import annotations

import json
import shutil

import pytest
from click.testing import CliRunner

import irmocap
from irmocap.cli import main
from net_helpers import run_in_network_namespace

pytestmark = pytest.mark.skipif(not irmocap.build_features()["aravis"]["enabled"],
                                reason="built without Aravis (IRMOCAP_WITH_ARAVIS=OFF)")

needs_fake_gige = pytest.mark.skipif(
    shutil.which("arv-fake-gv-camera-0.8") is None or shutil.which("unshare") is None,
    reason="needs arv-fake-gv-camera-0.8 (Debian aravis-tools) and util-linux unshare for a private network namespace")


@pytest.fixture(scope="module")
def namespace_run():
    return run_in_network_namespace("aravis_run.py", timeout=180)


@needs_fake_gige
def test_a_session_grabs_synchronized_sets_from_two_gige_cameras(namespace_run):
    r = namespace_run
    assert r["discovered"], "the fake cameras were not discovered"
    both = r["both"]
    assert both["frames"] >= 20, both  # 2 s at 25 frames/s
    assert both["complete"] >= both["frames"] * 0.6, both
    assert both["timestamps_increase"], both
    assert both["max_spread_ns"] <= 12_000_000, both  # set members within the tolerance
    assert both["pattern_ok"] > 0 and both["pattern_bad"] == 0, both
    stats = r["stats_continue"]
    assert stats["source_failed_buffers"] == 0
    assert set(r["camera_stats"]) == {"cam0", "cam1"}
    assert r["camera_stats"]["cam0"]["frames"] >= 20


@needs_fake_gige
def test_a_killed_camera_is_reported_and_the_session_goes_on_without_it(namespace_run):
    r = namespace_run
    lost = [e for e in r["events_after_kill"] if e["kind"] == "SourceEventKind.CAMERA_LOST"]
    assert lost, r["events_after_kill"]
    assert lost[0]["camera"] == 1 and lost[0]["name"] == "cam1"
    assert "camera cam1 (127.0.0.2) lost" in lost[0]["message"]
    assert "going on without it" in lost[0]["message"]
    delay_ms = (lost[0]["t_ns"] - r["killed_ns"]) / 1e6
    assert delay_ms < 1000, delay_ms  # by design ~170 ms (150 ms timeout); generous for a loaded machine
    one = r["one"]
    assert one["missing_cam1"] >= 10, one  # frames kept coming with camera 0 alone
    assert one["missing_cam1_image_none"] == one["missing_cam1"]  # a missing camera has no image
    assert one["dropped_events"] == one["missing_cam1"]  # and each such frame says so
    assert r["stats_continue"]["source_cameras_lost"] == 1
    assert not r["camera_stats"]["cam1"]["connected"]


@needs_fake_gige
def test_on_loss_stop_ends_the_session_with_an_error_naming_the_camera(namespace_run):
    stop = namespace_run["stop_policy"]
    assert namespace_run["rediscovered"]
    assert stop["frames"] >= 10
    assert "camera cam1 (127.0.0.2) lost" in stop["error"], stop
    assert "stopping (on_loss = stop)" in stop["error"]


@needs_fake_gige
def test_irmocap_cameras_lists_the_fake_cameras_and_says_when_there_are_none(namespace_run):
    listed = namespace_run["cli_list"]
    assert listed["returncode"] == 0, listed
    for text in ("CAM1", "CAM2", "127.0.0.1", "127.0.0.2", "Aravis", "aravis:CAM1,CAM2"):
        assert text in listed["stdout"], listed["stdout"]
    rows = json.loads(namespace_run["cli_json"]["stdout"])
    assert {(row["source_id"], row["address"]) for row in rows} == {("CAM1", "127.0.0.1"), ("CAM2", "127.0.0.2")}
    assert all(row["backend"] == "aravis" and row["protocol"] == "GigEVision" for row in rows)
    none = namespace_run["cli_none"]
    assert none["returncode"] == 3, none
    assert "no cameras found" in none["stderr"] and "irmocap cameras" in none["stderr"], none


def test_irmocap_cameras_explains_itself():
    result = CliRunner().invoke(main, ["cameras", "--help"], prog_name="irmocap")
    assert result.exit_code == 0
    for text in ("List the live cameras", "aravis:cam0=CAM1,cam1=CAM2", "Exits with code 3", "--json", "--backend"):
        assert text in result.output, result.output
    assert "cameras" in CliRunner().invoke(main, ["--help"], prog_name="irmocap").output


def test_the_in_process_fake_camera_is_listed_and_opens_in_a_session(tmp_path):
    irmocap.enable_aravis_fake_interface()
    fakes = [c for c in irmocap.list_aravis_cameras() if c.device_id == "Fake_1"]
    assert len(fakes) == 1 and fakes[0].vendor == "Aravis" and fakes[0].backend == "aravis"
    rig = tmp_path / "rig.toml"
    irmocap.thesis_rig(1, width=64, height=48).save(str(rig))
    with irmocap.Session(source="aravis:cam0=Fake_1?fps=50&region=0,0,64,48", rig=str(rig)) as session:
        frames = []
        for fc in session:
            frames.append((fc.cameras_present[0], fc.device_frame_ids[0], fc.image(0).copy()))
            if len(frames) == 5:
                break
    ids = [f[1] for f in frames]
    assert all(f[0] for f in frames) and ids == sorted(ids) and len(set(ids)) == 5
    import numpy as np
    for _, frame_id, image in frames:  # the fake's test pattern (gain 0, 10 ms exposure)
        want = (np.add.outer(np.arange(48), np.arange(64)) + frame_id) % 255
        assert (image == want).all()


def test_bad_live_sources_say_what_to_do(tmp_path):
    rig = tmp_path / "rig.toml"
    irmocap.thesis_rig(1, width=64, height=48).save(str(rig))
    with pytest.raises(ValueError, match="unknown pixel format 'BGR8'"):
        irmocap.Session(source="aravis:cam0=Fake_1?pixel_format=BGR8", rig=str(rig))
    with pytest.raises(ValueError, match="unknown option 'exposure'"):
        irmocap.Session(source="aravis:cam0=Fake_1?exposure=100", rig=str(rig))
    with pytest.raises(ValueError, match=r"use \"replay:<session folder>\", \"aravis:<id>,<id>\""):
        irmocap.Session(source="gige:cam0", rig=str(rig))
    irmocap.enable_aravis_fake_interface()
    with pytest.raises(RuntimeError, match="no Aravis camera 'NOPE' found"):
        irmocap.Session(source="aravis:cam0=NOPE", rig=str(rig))


@needs_fake_gige
def test_a_recording_from_the_fake_cameras_replays_frame_identical():
    """Issue 6: the recorder writes a session from the GigE cameras while tracking runs; the replay
    source plays it back with every recorded image identical (SHA-256 per camera and timestamp)."""
    r = run_in_network_namespace("aravis_record_run.py", timeout=180, result_prefix="RESULT ")
    assert r["discovered"], "the fake cameras were not discovered"
    status, captured, replayed = r["status"], r["captured"], r["replayed"]
    assert status["finished"] and not status["error"], status
    assert len(captured) >= 2 * 50, len(captured)  # about 4 s of 2 cameras at 25 frames/s
    # Every image the replay delivers was captured, bit for bit, at the same timestamp...
    assert replayed and all(captured.get(key) == value for key, value in replayed.items())
    # ...and every captured image was recorded, except frames the recording lists as dropped.
    missing = set(captured) - set(replayed)
    assert len(missing) <= r["dropped_rows"] * 2, (len(missing), r["dropped_rows"])
    assert r["replayed_frames"] == status["written"]
