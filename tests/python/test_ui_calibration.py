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
from chromium import CHROMIUM, assert_every_camera_framed, open_studio_page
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
        assert_every_camera_framed(page, ["cam0", "cam1"])  # the session's own rig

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

        # The collection ends by itself once every frame is in, and may do so at any moment, so the
        # button is pressed in the page only if it is still enabled (one atomic step, no race).
        page.evaluate("""() => { const stop = document.getElementById('btn-calib-stop');
            if (!stop.disabled) stop.click(); }""")
        page.wait_for_function("document.getElementById('calibration').dataset.state === 'collected'")
        page.click("#btn-calib-solve")
        page.wait_for_selector("#calib-status", timeout=60000)
        status = page.text_content("#calib-status")
        assert status in ("good", "weak"), status
        rows = page.eval_on_selector_all(".calib-table tbody tr", "rows => rows.map(r => r.cells[3].textContent)")
        assert len(rows) == 2 and all(float(rms) < 0.5 for rms in rows), rows
        result = runner_result(background)
        assert result["report"]["ok"]
        check_coverage_picture_and_table_agree(page, result["report"])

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
        # The 3D view rebuilt its cameras from the new hello: two camera glyphs and labels, cam0's at
        # the new rig's origin (none left from the old rig), and one set of joints and bones.
        glyphs = page.evaluate("""window.studio.scene.rigObjects.children
            .filter((o) => o.userData.camera).map((o) => [o.userData.camera, ...o.userData.center_mm])""")
        assert sorted(name for name, *_ in glyphs) == ["cam0", "cam1"], glyphs
        assert [max(map(abs, xyz)) < 1 for name, *xyz in glyphs if name == "cam0"] == [True], glyphs
        assert page.eval_on_selector_all("#scene .camera-label", "labels => labels.map((l) => l.textContent)") == ["cam0", "cam1"]
        assert page.evaluate("window.studio.scene.skeleton.children.length") == 21  # 20 joints + the bones
        # ... and framed the new rig: in the wand's frame the two cameras stand one behind the other
        # along the front view's line of sight (their names apart all the same).
        assert_every_camera_framed(page, ["cam0", "cam1"])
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


@pytest.fixture(scope="module")
def looping_studio(wave, tmp_path_factory):
    """The wave replayed in a loop, as `irmocap ui recordings/wand` does by default."""
    folder, _ = wave
    runner = SessionRunner(SessionSpec(source=folder, loop=True))
    with BackgroundStudio(StudioServer(runner, workdir=tmp_path_factory.mktemp("looping_out")), port=0) as background:
        yield runner, background
    runner.close()


def collection_on_page(page) -> dict:
    """What the wizard's panel shows, read at once (one status message paints all of it)."""
    return page.evaluate("""() => {
        const $ = (id) => document.getElementById(id);
        return {
            state: $('calibration').dataset.state,
            frames: Number($('calibration').dataset.frames || 0),
            calibrate_enabled: !$('btn-calib-solve').disabled,
            waiting: $('calib-waiting').hidden ? '' : $('calib-waiting').textContent,
            progress: $('calib-progress-text').textContent,
            seen: [...document.querySelectorAll('#calib-cameras .calib-camera')].map((b) => Number(b.dataset.framesSeen)),
            save_row_visible: $('calib-save-row').getClientRects().length > 0,
        };
    }""")


def wait_for_collected_frames(page, at_least: int) -> dict:
    page.wait_for_function(f"Number(document.getElementById('calibration').dataset.frames) >= {at_least}", timeout=30000)
    time.sleep(0.4)  # the status after the last frame (every 0.25 s)
    return collection_on_page(page)


def test_a_looping_replay_counts_each_frame_once_and_calibrate_waits_for_enough_frames(looping_studio, wave):
    """Issue 17: the Save row showed before anything was calibrated, Calibrate was offered with no
    frame, and a looping replay counted the wave's frames again on every pass ("373 of 373" from
    a 300-frame take). Collected from the middle of the take, stepped, sought back over frames
    already in, and played on through the loop's restart: each of the 200 frames counts once, the
    collection ends by itself with the whole take, and what it hands the calibration is what
    `irmocap calibrate wand` reads from the folder, frame for frame. Then the report's coverage
    picture and its table agree, under a legend."""
    playwright_sync = pytest.importorskip("playwright.sync_api", reason="playwright (PyPI) is not installed")
    if not CHROMIUM.exists():
        pytest.skip("Debian chromium is not installed (apt-get install chromium)")
    runner, background = looping_studio
    folder, _ = wave
    token = background.server.token
    minimum = irmocap.WandCalibrationOptions().min_frames_per_camera

    def transport(body):
        assert post(background.api("api/transport"), body, token)[0] == 200, body

    with playwright_sync.sync_playwright() as p:
        browser, page, errors = open_studio_page(p, background.url)
        shown = collection_on_page(page)
        assert not shown["save_row_visible"], "the Save row shows before anything is calibrated"
        assert not shown["calibrate_enabled"], "Calibrate is offered before anything is collected"

        transport({"action": "pause"})
        transport({"action": "seek", "frame": 100})  # paused there: frame 100 is shown, before collecting
        page.click("#btn-calib-collect")
        page.wait_for_function("document.getElementById('calibration').dataset.state === 'collecting'")
        shown = collection_on_page(page)
        assert shown["frames"] == 0 and not shown["calibrate_enabled"] and "no frames yet" in shown["waiting"], shown

        transport({"action": "step", "frames": 20})
        shown = wait_for_collected_frames(page, 15)
        assert min(shown["seen"]) < minimum and not shown["calibrate_enabled"], shown
        assert f"in {minimum} frames to calibrate" in shown["waiting"], shown
        assert not shown["save_row_visible"]

        transport({"action": "step", "frames": 25})
        shown = wait_for_collected_frames(page, 40)
        assert min(shown["seen"]) >= minimum and shown["calibrate_enabled"] and not shown["waiting"], shown
        before = shown["frames"]

        transport({"action": "seek", "frame": 110})  # back over frames already collected
        transport({"action": "step", "frames": 10})
        deadline = time.monotonic() + 30
        while background.server.wizard.collector.status()["repeated_frames"] < 10 and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.4)
        assert collection_on_page(page)["frames"] == before, "frames delivered again were counted again"

        transport({"action": "play"})  # on to the end, round the loop, and on
        most = 0
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            shown = collection_on_page(page)
            most = max(most, shown["frames"])
            if shown["state"] == "collected":
                break
            time.sleep(0.05)
        assert shown["state"] == "collected", f"the collection did not end with the whole take: {shown}"
        assert most == shown["frames"] == FRAMES, (most, shown)
        assert f"of the take's {FRAMES} frames, {FRAMES} collected: the whole take" in shown["progress"], shown
        status = background.server.wizard.collector.status()
        assert status["repeated_frames"] >= 10 and status["usable_frames"] <= FRAMES, status
        live, cli = background.server.wizard.collector.recording(), irmocap.read_wand_session(folder, WAND_MM)
        assert live.num_frames == cli.num_frames == FRAMES
        for a, b in zip(live.blobs, cli.blobs):  # every frame once, in the take's order
            for pa, pb in zip(a, b):
                np.testing.assert_array_equal(pa, pb)
        assert page.get_attribute("#calib-legend .legend-item[data-kind='covered']", "data-kind") == "covered"

        page.click("#btn-calib-solve")
        page.wait_for_selector("#calib-status", timeout=60000)
        report = runner_result(background)["report"]
        assert report["ok"] and report["frames"]["total"] == FRAMES, report["frames"]
        page.wait_for_function("document.getElementById('calib-save-row').getClientRects().length > 0")
        check_coverage_picture_and_table_agree(page, report)
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / "ui_calibration_report.png"), full_page=True)
        assert not errors, f"JavaScript errors on the page: {errors}"
        browser.close()


def check_coverage_picture_and_table_agree(page, report: dict) -> None:
    """Per camera: the picture's nine cells hold the report's counts, coloured as the legend says
    for the report's threshold, and the table's "k/9" is the number of cells the picture shows
    covered."""
    rows = page.eval_on_selector_all("#calib-report-table tbody tr",
                                     "rows => rows.map((r) => [r.dataset.camera, r.cells[4].textContent])")
    pictures = page.eval_on_selector_all("#calib-coverage .calib-camera", """boxes => boxes.map((b) => [b.dataset.camera,
        [...b.querySelectorAll('.calib-regions span')].map((c) =>
            [c.className, Number(c.dataset.count), c.textContent, getComputedStyle(c).backgroundColor])])""")
    legend = page.eval_on_selector_all("#calib-report-legend .legend-item", """items => items.map((i) =>
        [i.dataset.kind, i.textContent, getComputedStyle(i.querySelector('.swatch')).backgroundColor])""")
    minimum = report["region_min_samples"]
    assert minimum == irmocap._core.COVERED_REGION_MIN_SAMPLES
    colours = {kind: colour for kind, _, colour in legend}
    assert [kind for kind, _, _ in legend] == ["covered", "few", "none"] and len(set(colours.values())) == 3, legend
    assert f"covered: {minimum} or more" in legend[0][1], legend
    assert len(rows) == len(pictures) == len(report["cameras"]) == 2, (rows, pictures)
    for (row_name, regions), (picture_name, cells), camera in zip(rows, pictures, report["cameras"]):
        assert row_name == picture_name == camera["name"]
        assert [count for _, count, _, _ in cells] == camera["coverage"]
        for kind, count, text, colour in cells:
            expected = "covered" if count >= minimum else "few" if count > 0 else "none"
            assert kind == expected and colour == colours[expected] and text == str(count), (camera["name"], cells)
        covered = sum(kind == "covered" for kind, _, _, _ in cells)
        assert regions == f"{covered}/9" == f"{round(camera['coverage_fraction'] * 9)}/9", (regions, cells)


def runner_result(background) -> dict:
    with urllib.request.urlopen(urllib.request.Request(background.api("api/calibration"), headers=background.headers), timeout=30) as response:
        return json.loads(response.read())
