"""The studio's calibration wizard (issue 7, panel 5): a wand wave, rendered by the simulator and
replayed, collected from the running session, calibrated and saved -- first without a browser
(the collector gives calibrate_wand exactly what `irmocap calibrate wand` reads from the folder),
then driven in headless Chromium: the coverage fills in while the wave plays, the report shows
its reasons, the rig is saved (asking before it overwrites) and the session goes on with it."""

from __future__ import annotations

import json
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest

import irmocap
from chromium import CHROMIUM, open_studio_page
from irmocap import simulate
from irmocap.ui.access import TOKEN_HEADER
from irmocap.ui import BackgroundStudio, SessionRunner, SessionSpec, StudioServer
from irmocap.ui.calibration_wizard import CalibrationWizard, WandCollector

REPO = Path(__file__).resolve().parents[2]
ARTIFACTS = REPO / "tests" / "artifacts"
VOLUME = (900.0, 900.0, 600.0)
WAND_MM = 500.0
FRAMES = 200
FPS = 100.0


@pytest.fixture(scope="module")
def wave(tmp_path_factory):
    """A 500 mm wand waved through the volume in front of the thesis' two cameras, 2 s at 100 fps."""
    root = tmp_path_factory.mktemp("wand_wave")
    rig = simulate.thesis_rig(2)
    _, ends = irmocap.simulate_wand_session(rig, volume_half_size_mm=VOLUME, num_frames=FRAMES, seed=8)
    irmocap.render_session(root / "wand", rig, ends, FPS)
    return root / "wand", rig


@pytest.fixture(scope="module")
def lframe(wave):
    """The L-frame (500 x 300 mm, markers 7 mm above the floor) lying still, 20 frames."""
    folder, rig = wave
    spec = irmocap.LFrameSpec(marker_height_mm=7.0)
    markers = np.repeat(irmocap.lframe_markers(spec)[None], 20, axis=0)
    irmocap.render_session(folder.parent / "lframe", rig, markers, FPS)
    return folder.parent / "lframe", spec


def collect_floor(wizard: CalibrationWizard, runner: SessionRunner) -> dict:
    wizard.floor_start(500.0, 300.0, 7.0)
    runner.start()
    deadline = time.monotonic() + 60
    while not runner.session.finished and time.monotonic() < deadline:
        time.sleep(0.02)
    time.sleep(0.2)  # the last frames through the callback queue
    return wizard.floor_set()


def test_wand_then_floor_in_the_wizard_recovers_the_room_frame(wave, lframe):
    """The wizard's two steps give the rig `calibrate wand` + `calibrate floor` give: the wand wave
    calibrated (in camera 0's frame), then the L-frame puts it into the room, where the rendering's
    true cameras are."""
    wand_folder, truth = wave
    lframe_folder, spec = lframe
    runner = SessionRunner(SessionSpec(source=lframe_folder, loop=False))
    try:
        wizard = CalibrationWizard(runner)
        wizard.collector = WandCollector(truth, WAND_MM)
        with irmocap.Session(source=f"replay:{wand_folder}") as session:
            for fc in session:
                wizard.collector.add(fc)
        assert wizard.calibrate()["report"]["ok"]
        state = collect_floor(wizard, runner)
    finally:
        runner.close()
    floor = state["floor"]
    assert floor["on"] == "the calibrated rig" and floor["collection"]["frames"] == 20, floor
    assert floor["result"]["ok"], floor["result"]["reasons"]
    assert abs(floor["result"]["x_leg_mm"] - 500.0) < 2 and abs(floor["result"]["y_leg_mm"] - 300.0) < 2
    # What the CLI computes from the two folders.
    cli = irmocap.reference_from_lframe(wizard.result.rig, irmocap.detect_session_blobs(lframe_folder)[2], spec)
    for c in range(len(truth)):
        np.testing.assert_allclose(np.asarray(wizard.floored_rig[c].center), np.asarray(cli.apply(wizard.result.rig)[c].center),
                                   atol=1e-6)
        np.testing.assert_allclose(np.asarray(wizard.floored_rig[c].center), np.asarray(truth[c].center), atol=5.0)


def test_the_floor_alone_aligns_the_sessions_rig_and_saves_it(wave, lframe, tmp_path):
    lframe_folder, _ = lframe
    _, truth = wave
    runner = SessionRunner(SessionSpec(source=lframe_folder, loop=False))
    try:
        wizard = CalibrationWizard(runner)
        with pytest.raises(ValueError, match="no L-frame collected"):
            wizard.floor_set()
        with pytest.raises(ValueError, match="must differ"):
            wizard.floor_start(300.0, 300.0, 0.0)
        state = collect_floor(wizard, runner)
        assert state["floor"]["on"] == "the session's rig" and state["floor"]["result"]["ok"]
        saved = wizard.save(tmp_path / "room", overwrite=False)["saved"]
    finally:
        runner.close()
    rig = irmocap.Rig.load(saved)
    assert saved.endswith("room.toml") and not (tmp_path / "room.report.json").exists()  # no wand: no report
    for c in range(len(truth)):  # the session's rig was the true one: it stays where it was
        np.testing.assert_allclose(np.asarray(rig[c].center), np.asarray(truth[c].center), atol=5.0)


def shifted_rig(rig, offset_mm) -> irmocap.Rig:
    """The same cameras with the world moved by offset_mm: everything reconstructs offset_mm away
    (an old calibration after the room's origin moved)."""
    d = np.asarray(offset_mm, dtype=float)
    return irmocap.Rig([irmocap.Camera(c.name, c.model, np.asarray(c.rotation), np.asarray(c.translation) - np.asarray(c.rotation) @ d)
                        for c in rig.cameras])


def marker_errors_mm(fc, expected_mm: np.ndarray) -> np.ndarray:
    """Per expected marker, the distance to the nearest reconstructed one."""
    found = np.asarray(fc.markers3d, dtype=float).reshape(-1, 3)
    return np.array([np.min(np.linalg.norm(found - m, axis=1)) for m in expected_mm])


def test_the_saved_rig_runs_the_session_from_then_on(wave, lframe, tmp_path):
    """A session on a rig that puts everything 400 mm off: the wizard's wand and floor steps, saved
    with 'use', and the session's next frames are reconstructed in the room frame -- the L-frame's
    markers where they lie. A rig of other cameras, a missing file and a running recording are
    refused, and the session goes on as it was."""
    wand_folder, truth = wave
    lframe_folder, spec = lframe
    offset = np.array([400.0, -250.0, 100.0])
    shifted_rig(truth, offset).save(tmp_path / "old.toml")
    irmocap.Rig([irmocap.Camera(f"other{c}", cam.model, np.asarray(cam.rotation), np.asarray(cam.translation))
                 for c, cam in enumerate(truth.cameras)]).save(tmp_path / "other.toml")
    expected = irmocap.lframe_markers(spec)
    runner = SessionRunner(SessionSpec(source=lframe_folder, rig=tmp_path / "old.toml", loop=False))
    try:
        wizard = CalibrationWizard(runner)
        wizard.collector = WandCollector(runner.rig, WAND_MM)
        with irmocap.Session(source=f"replay:{wand_folder}") as session:
            for fc in session:
                wizard.collector.add(fc)
        assert wizard.calibrate()["report"]["ok"]
        assert collect_floor(wizard, runner)["floor"]["result"]["ok"]
        _, before = runner.latest()
        assert np.all(marker_errors_mm(before, expected + offset) < 3.0)  # the old rig's frame
        del before

        with pytest.raises(FileNotFoundError, match="missing.toml does not exist"):
            runner.use_rig(tmp_path / "missing.toml")
        with pytest.raises(irmocap.FileError, match="other.toml: has no camera"):
            runner.use_rig(tmp_path / "other.toml")
        assert runner.spec.rig == tmp_path / "old.toml"
        runner.start_recording(tmp_path / "take")
        with pytest.raises(ValueError, match="a recording is running: stop it first, then use the new rig"):
            wizard.save(tmp_path / "room", overwrite=False, use=True)
        assert not (tmp_path / "room.toml").exists()  # refused before anything was written
        runner.stop_recording()

        state = wizard.save(tmp_path / "room", overwrite=False, use=True)
        assert state["in_use"] == state["saved"] == str(tmp_path / "room.toml")
        assert runner.spec.rig == tmp_path / "room.toml"
        for c in range(len(truth)):
            np.testing.assert_allclose(np.asarray(runner.rig[c].center), np.asarray(truth[c].center), atol=5.0)
        # The replay had played to its end: the new session waits there, and Start plays it from 0.
        assert runner.status()["state"] == "stopped"
        runner.start()
        deadline = time.monotonic() + 60
        while not runner.session.finished and time.monotonic() < deadline:
            time.sleep(0.02)
        time.sleep(0.2)
        assert runner.session.stats["frames_processed"] == 20
        _, after = runner.latest()
        assert after is not None and np.all(marker_errors_mm(after, expected) < 3.0), marker_errors_mm(after, expected)
        del after
    finally:
        runner.close()


def baseline_mm(rig) -> float:
    return float(np.linalg.norm(np.asarray(rig[0].center) - np.asarray(rig[1].center)))


def without_times(report) -> dict:
    data = json.loads(report.to_json())
    data.pop("time_s")
    data["adjustment"].pop("time_s")
    return data


def test_the_collector_hands_the_calibration_what_the_cli_reads(wave):
    folder, truth = wave
    collector = WandCollector(truth, WAND_MM)
    with irmocap.Session(source=f"replay:{folder}") as session:
        for fc in session:
            collector.add(fc)
    status = collector.status()
    assert status["frames"] == FRAMES and status["usable_frames"] > 0.9 * FRAMES, status
    live = collector.recording()
    cli = irmocap.read_wand_session(folder, WAND_MM)
    assert live.num_frames == cli.num_frames
    for a, b in zip(live.blobs, cli.blobs):
        for pa, pb in zip(a, b):
            np.testing.assert_array_equal(pa, pb)
    ours, theirs = irmocap.calibrate_wand(live), irmocap.calibrate_wand(cli)
    assert ours.ok and without_times(ours.report) == without_times(theirs.report)
    for c in range(len(truth)):  # the same rig, bit for bit
        np.testing.assert_array_equal(ours.rig[c].rotation, theirs.rig[c].rotation)
        np.testing.assert_array_equal(ours.rig[c].translation, theirs.rig[c].translation)
    assert abs(baseline_mm(ours.rig) - baseline_mm(truth)) < 2.0
    # The live coverage counts regions the way the report does.
    for live_cam, report_cam in zip(status["cameras"], ours.report.cameras):
        assert live_cam["regions_covered"] == round(report_cam.coverage_fraction * 9), (live_cam, report_cam.coverage)
        assert live_cam["frames_seen"] >= report_cam.frames_seen


def test_bad_wand_lengths_and_calibrating_nothing_are_refused(wave):
    _, truth = wave
    with pytest.raises(ValueError, match="wand length must be >= 0 mm"):
        WandCollector(truth, -5.0)
    with pytest.raises(ValueError, match="no frames collected yet"):
        WandCollector(truth, WAND_MM).recording()


def post(url: str, body: dict, token: str) -> tuple[int, dict]:
    request = urllib.request.Request(url, data=json.dumps(body).encode(),
                                     headers={"Content-Type": "application/json", TOKEN_HEADER: token})
    try:
        with urllib.request.urlopen(request, timeout=30) as response:
            return response.status, json.loads(response.read())
    except urllib.error.HTTPError as error:
        return error.code, json.loads(error.read())


@pytest.fixture(scope="module")
def studio(wave, tmp_path_factory):
    folder, _ = wave
    base = tmp_path_factory.mktemp("wizard_out")
    runner = SessionRunner(SessionSpec(source=folder, loop=False))
    with BackgroundStudio(StudioServer(runner, workdir=base), port=0) as background:
        yield runner, background, base
    runner.close()


def test_the_calibration_api_says_what_is_wrong(studio):
    _, background, _ = studio
    api = background.api("api/calibration")
    token = background.server.token
    assert post(api, {"action": "calibrate"}, token) == (400, {"error": "nothing collected: start collecting first"})
    code, answer = post(api, {"action": "start"}, token)
    assert code == 400 and "wand length in mm" in answer["error"]
    code, answer = post(api, {"action": "start", "wand_mm": -1}, token)
    assert code == 400 and ">= 0 mm" in answer["error"]
    code, answer = post(api, {"action": "save", "path": "rig.toml"}, token)
    assert code == 400 and "no calibration to save" in answer["error"]
    code, answer = post(api, {"action": "spin"}, token)
    assert code == 400 and "use start, stop, clear, calibrate, floor_start" in answer["error"]
    assert post(api, {"action": "floor_set"}, token) == (
        400, {"error": "no L-frame collected: lay the L-frame in the volume and collect it first"})
    code, answer = post(api, {"action": "floor_start", "x_leg_mm": "long"}, token)
    assert code == 400 and "the L-frame needs numbers" in answer["error"]
    with pytest.raises(urllib.error.HTTPError):
        urllib.request.urlopen(urllib.request.Request(api + "/coverage.png", headers=background.headers), timeout=30)


def test_the_wizard_in_the_browser_collects_calibrates_and_saves(studio, wave):
    playwright_sync = pytest.importorskip("playwright.sync_api", reason="playwright (PyPI) is not installed")
    if not CHROMIUM.exists():
        pytest.skip("Debian chromium is not installed (apt-get install chromium)")
    runner, background, base = studio
    _, truth = wave
    with playwright_sync.sync_playwright() as p:
        browser, page, errors = open_studio_page(p, background.url)

        # A wand length that is not one is refused on the page.
        page.fill("#calib-wand-mm", "0")
        page.click("#btn-calib-collect")
        page.wait_for_function("document.getElementById('calib-message').textContent.includes('wand length')")

        page.fill("#calib-wand-mm", str(WAND_MM))
        page.click("#btn-calib-collect")
        page.wait_for_function("document.getElementById('calibration').dataset.state === 'collecting'")
        page.click("#btn-start")
        # The coverage fills in while the wave plays: the usable count is seen growing.
        seen = set()
        deadline = time.monotonic() + 60
        while not runner.session.finished and time.monotonic() < deadline:
            seen.add(int(page.get_attribute("#calibration", "data-usable") or 0))
            time.sleep(0.1)
        assert runner.session.finished, "the wave did not play to its end"
        assert len({n for n in seen if 0 < n < FRAMES}) >= 2, f"the coverage did not update live: {sorted(seen)}"
        page.wait_for_function(f"Number(document.getElementById('calibration').dataset.usable) > {0.9 * FRAMES}")
        covered = page.eval_on_selector_all(".calib-camera", "boxes => boxes.map(b => Number(b.dataset.covered))")
        assert len(covered) == 2 and all(n >= 6 for n in covered), covered

        page.click("#btn-calib-stop")
        page.wait_for_function("document.getElementById('calibration').dataset.state === 'collected'")
        page.click("#btn-calib-solve")
        page.wait_for_selector("#calib-status", timeout=60000)
        status = page.text_content("#calib-status")
        assert status in ("good", "weak"), status
        rows = page.eval_on_selector_all(".calib-table tbody tr", "rows => rows.map(r => r.cells[3].textContent)")
        assert len(rows) == 2 and all(float(rms) < 0.5 for rms in rows), rows
        page.wait_for_function("document.getElementById('calib-coverage').naturalWidth > 0")
        result = runner_result(background)
        assert result["report"]["ok"]

        # Save, then save again: the page asks before it overwrites.
        page.fill("#calib-path", "calibrated")
        page.click("#btn-calib-save")
        page.wait_for_function("document.getElementById('calib-message').textContent.includes('rig saved')")
        saved = base / "calibrated.toml"
        assert saved.exists() and (base / "calibrated.report.json").exists(), sorted(base.iterdir())
        rig = irmocap.Rig.load(str(saved))
        assert abs(baseline_mm(rig) - baseline_mm(truth)) < 2.0
        # "use it in this session" (ticked by default): the session runs on the saved rig, and the
        # page got a new hello with its cameras (the wand's rig is in camera 0's frame).
        assert "the session runs on it now" in page.text_content("#calib-message")
        assert runner.spec.rig == saved and np.linalg.norm(np.asarray(truth[0].center)) > 500
        page.wait_for_function("window.studio.hello.cameras[0].center_mm.every((v) => Math.abs(v) < 1)")
        # The 3D view rebuilt its cameras from the new hello: two camera labels, cam0's at the new
        # rig's origin (none left from the old rig), and one set of joints and bones.
        labels = page.evaluate("""window.studio.scene.rigObjects.children
            .filter((o) => o.userData.camera).map((o) => [o.userData.camera, o.position.x, o.position.y])""")
        assert sorted(name for name, _, _ in labels) == ["cam0", "cam1"], labels
        assert [abs(x) < 1 and abs(y) < 1 for name, x, y in labels if name == "cam0"] == [True], labels
        assert page.evaluate("window.studio.scene.skeleton.children.length") == 21  # 20 joints + the bones
        asked = []
        page.once("dialog", lambda dialog: (asked.append(dialog.message), dialog.dismiss()))
        page.click("#btn-calib-save")
        page.wait_for_function("document.getElementById('calib-message').textContent === 'not saved'")
        assert asked and "exists. Overwrite it?" in asked[0]

        # The floor step on the wand wave (two markers, not an L-frame): refused, with the reasons.
        page.click("#btn-floor-collect")
        page.wait_for_function("document.getElementById('calib-floor').dataset.state === 'collecting'")
        page.click("#btn-start")
        page.wait_for_function("!document.getElementById('btn-floor-set').disabled")
        page.click("#btn-floor-set")
        page.wait_for_selector("#floor-summary", timeout=60000)
        assert page.text_content("#floor-summary") == "the floor could not be set"
        assert page.eval_on_selector_all("#floor-result li", "items => items.length") >= 1
        assert page.get_attribute("#calib-floor", "data-state") == "failed"

        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / "ui_calibration_wizard.png"))
        assert not errors, f"JavaScript errors on the page: {errors}"
        browser.close()


def runner_result(background) -> dict:
    with urllib.request.urlopen(urllib.request.Request(background.api("api/calibration"), headers=background.headers), timeout=30) as response:
        return json.loads(response.read())
