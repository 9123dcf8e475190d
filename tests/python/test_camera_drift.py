"""Drift caught live (issue 19, item 4): a camera bumped mid-take is named within 5 s of take time,
by the "drift" stage (an event, Session.camera_drift, the studio's camera health, `irmocap replay`'s
summary), and `irmocap calibrate refine` re-estimates its new pose from the same ordinary take."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from irmocap import _core
from irmocap.cli import main
from irmocap.sample_takes import _rotation_about

FPS = 50.0
SECONDS = 7.0
MOVE_AT_S = 2.5  # after the drift stage's baseline (its first 2 s)
MOVED = 1  # the camera that is bumped
CAMERAS = 4


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args], prog_name="irmocap", catch_exceptions=False)


def plain(output: str) -> str:
    """The CLI's output as one line of words (the summary table wraps long cells)."""
    return " ".join(output.replace("│", " ").split())


def studio_rig() -> _core.Rig:
    """Four cameras on a ring around the actor's walk (3 m radius)."""
    return _core.ring_rig(CAMERAS, radius_mm=3000.0, target_mm=(950.0, 0.0, 900.0))


def bumped(rig: _core.Rig, camera: int, *, shift_mm=(0.0, 0.0, 0.0), turn_deg: float = 0.0,
           axis=(0.0, 0.0, 1.0)) -> _core.Rig:
    """`rig` with one camera's centre moved by shift_mm (world) and turned by turn_deg about axis (world)."""
    cameras = list(rig.cameras)
    c = cameras[camera]
    rotation = np.asarray(c.rotation, dtype=float) @ _rotation_about(np.asarray(axis, float), np.radians(turn_deg)).T
    centre = np.asarray(c.center, dtype=float) + np.asarray(shift_mm, dtype=float)
    cameras[camera] = _core.Camera(c.name, c.model, rotation, -rotation @ centre)
    return _core.Rig(cameras)


def render_take(folder: Path, moved_rig: _core.Rig | None) -> Path:
    """The simulator's actor walking (4 s loop) for SECONDS, seen by studio_rig(); from MOVE_AT_S on
    the images come from `moved_rig` (the session's rig.toml stays the one calibrated before)."""
    actor = _core.SyntheticActor()
    positions = np.array([actor.pose("walking", (f / FPS) % 4.0)["markers_mm"] for f in range(int(FPS * SECONDS))])
    _core.render_session(folder, studio_rig(), positions, FPS, moved_rig=moved_rig,
                         moved_from_frame=int(MOVE_AT_S * FPS))
    return folder


@pytest.fixture(scope="module")
def takes(tmp_path_factory) -> dict[str, tuple[Path, _core.Rig | None]]:
    root = tmp_path_factory.mktemp("drift")
    rig = studio_rig()
    moves = {
        "steady": None,
        # 2 mm in a direction neither along the camera's axis nor across it
        "shifted": bumped(rig, MOVED, shift_mm=2.0 * np.array([0.6, -0.48, 0.64])),
        "turned": bumped(rig, MOVED, turn_deg=0.1, axis=(0.3, 0.2, 1.0)),
    }
    return {name: (render_take(root / name, moved), moved) for name, moved in moves.items()}


def replay_drift(take: Path) -> tuple[list[tuple[float, int, str]], dict]:
    """The CAMERA_DRIFT events (take time s, camera, message) of a replay, and Session.camera_drift at its end."""
    events = []
    with _core.Session(source=f"replay:{take}") as s:
        assert "drift" in s.module_names
        for fc in s:
            for kind, camera, message in fc.events:
                if kind == _core.EventKind.CAMERA_DRIFT:
                    events.append((fc.timestamps_ns[0] * 1e-9, camera, message))
        drift = s.camera_drift
    return events, drift


@pytest.mark.parametrize("name", ["shifted", "turned"])
def test_a_camera_moved_2mm_or_turned_0_1_degrees_mid_take_is_named_within_5s_and_no_other(takes, name):
    events, drift = replay_drift(takes[name][0])
    assert len(events) == 1, events  # one camera named, once
    t_s, camera, message = events[0]
    assert camera == MOVED and f"camera 'cam{MOVED}' has moved" in message, events
    assert MOVE_AT_S < t_s <= MOVE_AT_S + 5.0, f"named {t_s - MOVE_AT_S:.2f} s after the move"
    states = [c["state"] for c in drift["cameras"]]
    assert states == ["drifted" if c == MOVED else "steady" for c in range(CAMERAS)], drift
    assert drift["cameras"][MOVED]["drifted_at_s"] == pytest.approx(t_s)
    assert drift["cameras"][MOVED]["shift_px"] > 5 * drift["cameras"][MOVED]["baseline_rms_px"]


def test_a_take_without_a_move_names_nobody(takes):
    events, drift = replay_drift(takes["steady"][0])
    assert events == []
    assert [c["state"] for c in drift["cameras"]] == ["steady"] * CAMERAS
    assert all(c["samples"] > 2000 for c in drift["cameras"]), drift


def test_replay_summary_names_the_moved_camera(takes):
    moved = run("replay", takes["turned"][0])
    assert moved.exit_code == 0, moved.output
    text = plain(moved.output)
    assert f"camera drift: cam{MOVED}" in text and "moved at" in text, moved.output
    assert f"Camera cam{MOVED} moved during the take" in text and "irmocap calibrate refine" in text, moved.output
    steady = run("replay", takes["steady"][0])
    assert steady.exit_code == 0, steady.output
    assert "none: every camera agrees with the others" in plain(steady.output), steady.output


def pose_error(a: _core.Camera, b: _core.Camera) -> tuple[float, float]:
    """Distance of the centres (mm) and angle between the orientations (degrees)."""
    centre = float(np.linalg.norm(np.asarray(a.center) - np.asarray(b.center)))
    turn = np.asarray(a.rotation).T @ np.asarray(b.rotation)
    return centre, float(np.degrees(np.arccos(np.clip((np.trace(turn) - 1.0) / 2.0, -1.0, 1.0))))


@pytest.mark.parametrize("name", ["shifted", "turned"])
def test_calibrate_refine_brings_the_moved_camera_within_0_3mm_and_0_02_degrees_of_its_new_pose(takes, name, tmp_path):
    take, moved_rig = takes[name]
    out = tmp_path / "refined.toml"
    result = run("calibrate", "refine", take, "--rig", take / "rig.toml", "--out", out)
    assert result.exit_code == 0, result.output
    assert "named by the drift watch" in plain(result.output) and f"cam{MOVED}" in result.output
    refined, before = _core.Rig.load(out), _core.Rig.load(take / "rig.toml")
    centre_mm, turn_deg = pose_error(refined[MOVED], moved_rig[MOVED])
    assert centre_mm <= 0.3 and turn_deg <= 0.02, (centre_mm, turn_deg)
    was_mm, was_deg = pose_error(before[MOVED], moved_rig[MOVED])  # what the move was
    assert was_mm > 1.5 or was_deg > 0.09
    for c in range(CAMERAS):  # the others hold the world: untouched, bit for bit
        if c != MOVED:
            assert np.array_equal(np.asarray(refined[c].rotation), np.asarray(before[c].rotation))
            assert np.array_equal(np.asarray(refined[c].translation), np.asarray(before[c].translation))
    if name == "turned":  # the same take gives the same rig, bit for bit
        again = _core.refine_camera_poses(take, before)["rig"]
        assert np.array_equal(np.asarray(again[MOVED].rotation), np.asarray(refined[MOVED].rotation))
        assert np.array_equal(np.asarray(again[MOVED].translation), np.asarray(refined[MOVED].translation))


def test_calibrate_refine_writes_beside_the_rig_and_never_over_a_file_unasked(takes, tmp_path):
    take, _ = takes["turned"]
    rig = tmp_path / "rig.toml"
    rig.write_text((take / "rig.toml").read_text())
    original = rig.read_text()
    first = run("calibrate", "refine", take, "--rig", rig)
    assert first.exit_code == 0, first.output
    assert (tmp_path / "rig.refined.toml").is_file() and rig.read_text() == original
    again = run("calibrate", "refine", take, "--rig", rig)
    assert again.exit_code == 1 and "rig.refined.toml exists" in plain(again.output), again.output
    into_rig = run("calibrate", "refine", take, "--rig", rig, "--out", rig)
    assert into_rig.exit_code == 1 and rig.read_text() == original, into_rig.output


def test_calibrate_refine_bad_input_gets_one_clear_line(takes, small_session, tmp_path):
    take, _ = takes["turned"]
    not_a_session = tmp_path / "empty"
    not_a_session.mkdir()
    cases = {
        "not a session": ([not_a_session, "--rig", take / "rig.toml"], "without session.toml, not a recorded session"),
        "no rig": ([take, "--rig", tmp_path / "none.toml"], "does not exist"),
        "nothing moved": ([takes["steady"][0], "--rig", takes["steady"][0] / "rig.toml"], "no camera moved during"),
        "unknown camera": ([take, "--rig", take / "rig.toml", "--camera", "cam9"], "there is no camera 'cam9'"),
        "two cameras": ([small_session, "--rig", small_session / "rig.toml", "--camera", "cam1"],
                        "two or more cameras stayed"),
    }
    wrong = bumped(studio_rig(), 0)  # the same cameras, one renamed: not the rig this take was captured with
    cams = list(wrong.cameras)
    cams[3] = _core.Camera("side", cams[3].model, cams[3].rotation, cams[3].translation)
    _core.Rig(cams).save(tmp_path / "wrong.toml")
    cases["rig with other cameras"] = ([take, "--rig", tmp_path / "wrong.toml"], "the rig has no camera 'cam3'")
    # An empty volume: no marker for the cameras that stayed to reconstruct.
    empty = tmp_path / "empty_volume"
    _core.render_session(empty, studio_rig(), np.full((20, 1, 3), np.nan), FPS)
    cases["no usable frames"] = ([empty, "--rig", empty / "rig.toml", "--camera", "cam1"],
                                 "nothing to re-estimate from")
    for what, (args, message) in cases.items():
        out = tmp_path / f"{what}.toml"
        result = run("calibrate", "refine", *args, "--out", out)
        assert result.exit_code == 1, (what, result.output)
        assert message in plain(result.output), (what, result.output)
        assert "Traceback" not in result.output and not out.exists(), what


def test_the_studio_shows_the_moved_camera_in_its_camera_health(takes):
    from irmocap.ui.runner import SessionRunner, SessionSpec

    runner = SessionRunner(SessionSpec(source=takes["turned"][0], paced=False, loop=False))
    try:
        runner.start()
        deadline = time.monotonic() + 60
        while not runner.session.finished and time.monotonic() < deadline:
            time.sleep(0.02)
        cameras = runner.status()["cameras"]
    finally:
        runner.close()
    assert [c["moved"] for c in cameras] == [c == MOVED for c in range(CAMERAS)], cameras
    assert not cameras[MOVED]["healthy"] and "moved at" in cameras[MOVED]["drift_note"]
    assert all(c["healthy"] and c["drift_note"] is None for i, c in enumerate(cameras) if i != MOVED), cameras


def test_the_studio_page_marks_the_moved_camera(takes):
    """In the browser: the session bar's camera dots say which camera moved (headless Chromium)."""
    playwright_sync = pytest.importorskip("playwright.sync_api", reason="playwright (PyPI) is not installed")
    from chromium import CHROMIUM, LAUNCH_ARGS, running_studio
    from irmocap.ui import SessionSpec

    if not CHROMIUM.exists():
        pytest.skip("Debian chromium is not installed (apt-get install chromium)")
    take = takes["turned"][0]
    with running_studio(SessionSpec(source=take, paced=False, loop=False), take.parent) as (runner, background):
        with playwright_sync.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=LAUNCH_ARGS)
            try:
                page = browser.new_page(viewport={"width": 1400, "height": 900})
                errors: list[str] = []
                page.on("pageerror", lambda error: errors.append(str(error)))
                page.goto(background.url)
                page.wait_for_selector("#camera-health .cam-dot.bad", timeout=60000)
                dots = page.eval_on_selector_all("#camera-health .cam-dot",
                                                 "ds => ds.map(d => [d.textContent, d.className, d.title])")
            finally:
                browser.close()
    assert [d[0] for d in dots] == [f"cam{c} moved" if c == MOVED else f"cam{c}" for c in range(CAMERAS)], dots
    assert "bad" in dots[MOVED][1] and "moved at" in dots[MOVED][2], dots
    assert not errors, errors


def test_with_two_cameras_a_move_makes_the_rig_inconsistent_and_no_camera_is_named(tmp_path):
    """Two cameras cannot tell which of them moved: the event names no camera (-1), the summary says
    the pair stopped agreeing, and `calibrate refine` explains why it cannot help."""
    rig = _core.ring_rig(2, radius_mm=3000.0, target_mm=(950.0, 0.0, 900.0))
    actor = _core.SyntheticActor()
    positions = np.array([actor.pose("walking", (f / FPS) % 4.0)["markers_mm"] for f in range(int(FPS * SECONDS))])
    take = tmp_path / "pair"
    _core.render_session(take, rig, positions, FPS, moved_rig=bumped(rig, 1, turn_deg=0.1, axis=(0.3, 0.2, 1.0)),
                         moved_from_frame=int(MOVE_AT_S * FPS))
    events, drift = replay_drift(take)
    assert [camera for _, camera, _ in events] == [-1], events
    assert MOVE_AT_S < events[0][0] <= MOVE_AT_S + 5.0 and "cannot be told from the other" in events[0][2]
    assert drift["pair_only"] and drift["inconsistent"]
    assert all(c["state"] != "drifted" for c in drift["cameras"])
    summary = plain(run("replay", take).output)
    assert "the two cameras stopped agreeing" in summary and "camera drift: cam" not in summary, summary
    refine = run("calibrate", "refine", take, "--rig", take / "rig.toml", "--camera", "cam1",
                 "--out", tmp_path / "r.toml")
    assert refine.exit_code == 1 and "two or more cameras stayed" in plain(refine.output), refine.output
