"""The studio in headless Chromium against a replayed simulator session (issue 7, web UI).

One server and one browser for the module: the views update frame by frame (DOM counters, data
attributes and canvas pixels), the arm-accuracy slider reaches the running fitter, reset asks
first, the export writes the chosen number of records, the transport seeks and steps, and joint
labels show on hover. Screenshots go to tests/artifacts/ (set IRMOCAP_UPDATE_SCREENSHOT=1 to
also refresh docs/ui.png, the README's picture).
"""

from __future__ import annotations

import os
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

import irmocap
from chromium import CHROMIUM, LAUNCH_ARGS, running_studio
from irmocap import simulate

playwright_sync = pytest.importorskip("playwright.sync_api", reason="playwright (PyPI) is not installed")
if not CHROMIUM.exists():
    pytest.skip("Debian chromium is not installed (apt-get install chromium)", allow_module_level=True)

from irmocap.ui import SessionSpec  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
ARTIFACTS = REPO / "tests" / "artifacts"
FPS = 240.0
FRAMES = 120
TIMEOUT_S = 30.0


def eventually(condition, what: str, timeout_s: float = TIMEOUT_S, every_s: float = 0.05):
    """Polls `condition` (generous timeout, shared 2-core machine); returns its last truthy value."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(every_s)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


@pytest.fixture(scope="module")
def take(tmp_path_factory):
    """The synthetic actor walking in front of the thesis' two cameras, 1 s at 240 frames/s."""
    actor = irmocap.SyntheticActor()
    poses = [actor.pose("walking", f / FPS) for f in range(FRAMES)]
    folder = tmp_path_factory.mktemp("ui_take")
    irmocap.render_session(folder / "rec", simulate.thesis_rig(2), np.stack([p["markers_mm"] for p in poses]), FPS,
                           marker_names=poses[0]["labels"])
    irmocap.save_models(folder / "models.toml", actor.models())
    actor.config().save(folder / "actor.mocap")
    return folder, actor


@pytest.fixture(scope="module")
def studio(take):
    folder, _ = take
    spec = SessionSpec(source=folder / "rec", models=folder / "models.toml", mocap=folder / "actor.mocap", speed=0.5)
    with running_studio(spec, folder) as (runner, background):
        yield runner, background


@pytest.fixture(scope="module")
def page(studio):
    _, background = studio
    with playwright_sync.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=LAUNCH_ARGS)
        page = browser.new_page(viewport={"width": 1400, "height": 900})
        errors = []
        page.on("pageerror", lambda error: errors.append(str(error)))
        page.goto(background.url)
        page.wait_for_function("document.getElementById('frame-index').dataset.frame >= 0",
                               timeout=TIMEOUT_S * 1000)
        yield page
        assert not errors, f"JavaScript errors on the page: {errors}"
        browser.close()


@pytest.fixture(autouse=True)
def playing_with_the_actors_config(studio, take):
    """Every test starts playing with the actor's own configuration."""
    runner, _ = studio
    _, actor = take
    runner.apply_config(actor.config())
    runner.play()
    yield


def frame_index(page) -> int:
    return int(page.get_attribute("#frame-index", "data-frame"))


def canvas_signature(page, selector: str) -> str:
    return page.eval_on_selector(selector, "c => c.toDataURL('image/png')")


def screenshot(page, name: str) -> Path:
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    path = ARTIFACTS / name
    page.screenshot(path=str(path))
    return path


def test_camera_views_and_the_3d_skeleton_update_frame_by_frame(page, studio):
    runner, _ = studio
    cameras = page.query_selector_all("#cameras canvas")
    assert len(cameras) == len(runner.rig) == 2
    seen_frames, camera_pixels, scene_pixels = set(), set(), set()
    joints = []

    def collect():
        seen_frames.add(frame_index(page))
        camera_pixels.add(canvas_signature(page, "#camera-0"))
        scene_pixels.add(page.evaluate("window.studio.scene.snapshot()"))
        joints.append(int(page.get_attribute("#scene", "data-joints") or 0))
        return len(seen_frames) >= 5 and len(camera_pixels) >= 3 and len(scene_pixels) >= 3

    eventually(collect, "five different frames with changing camera and 3D pixels")
    assert max(joints) >= 15, f"the 3D view shows too few joints: {joints}"
    # Every camera view carries the frame it drew and its blobs; the frame's data agrees.
    frame = page.evaluate("window.studio.lastFrame")
    assert len(frame["cameras"]) == 2 and frame["skeleton"]["num_set"] >= 15
    for i in range(2):
        assert int(page.get_attribute(f"#camera-{i}", "data-frame")) >= 0
        assert int(page.get_attribute(f"#camera-{i}", "data-blobs")) > 10
        assert int(page.get_attribute(f"#camera-{i}", "data-reprojected")) > 10
    assert any(axis["model"] == "vest" for axis in frame["cameras"][0]["axes"])
    assert page.evaluate("window.studio.lastStatus.state") == "playing"
    shot = screenshot(page, "ui_playing.png")
    if os.environ.get("IRMOCAP_UPDATE_SCREENSHOT"):
        shutil.copy(shot, REPO / "docs" / "ui.png")


def set_slider(page, selector: str, value: float) -> None:
    page.eval_on_selector(selector, "(el, v) => { el.value = v; el.dispatchEvent(new Event('input')); }", value)


def elbows_after(page, runner, frames_from: int, want: bool, what: str) -> None:
    """Waits until frames processed after `frames_from` show (want=True) or lack both elbows."""
    def check():
        if runner.session.stats["frames_processed"] <= frames_from + 5:
            return False
        joints = page.evaluate("window.studio.lastFrame.skeleton.joints")
        found = joints["l_elbow"] is not None and joints["r_elbow"] is not None
        lost = joints["l_elbow"] is None and joints["r_elbow"] is None
        return found if want else lost

    eventually(check, what)


def test_the_arm_accuracy_slider_retunes_the_running_fitter(page, studio, take):
    """The thesis' use of "arm accuracy": the upper arms were measured 60 mm too long, so with the
    actor's 30 mm no elbow lies in its sphere shell; widening the accuracy finds them again."""
    runner, _ = studio
    own = take[1].config()
    assert runner.config.arm_accuracy_mm == pytest.approx(own.arm_accuracy_mm)
    eventually(lambda: page.input_value("#arm-accuracy") == str(int(own.arm_accuracy_mm)), "the actor's accuracy shown")
    elbows_after(page, runner, runner.session.stats["frames_processed"], True, "elbows with the actor's config")
    too_long = own.left.shoulder_elbow_mm + 60
    page.click("#distances-summary")
    for side in ("left", "right"):
        set_slider(page, f"#dist-{side}-shoulder_elbow_mm", too_long)
    eventually(lambda: runner.config.right.shoulder_elbow_mm == pytest.approx(too_long), "the wrong distances")
    elbows_after(page, runner, runner.session.stats["frames_processed"], False, "no elbow with 30 mm")

    set_slider(page, "#arm-accuracy", 100)
    eventually(lambda: runner.config.arm_accuracy_mm == pytest.approx(100.0), "the fitter's new tolerance")
    eventually(lambda: page.get_attribute("body", "data-arm-accuracy") == "100", "the panel showing 100 mm")
    elbows_after(page, runner, runner.session.stats["frames_processed"], True, "elbows found within 100 mm")

    set_slider(page, "#arm-accuracy", own.arm_accuracy_mm)
    eventually(lambda: runner.config.arm_accuracy_mm == pytest.approx(own.arm_accuracy_mm), "30 mm again")
    elbows_after(page, runner, runner.session.stats["frames_processed"], False, "the elbows lost again")


def test_reset_asks_first_and_dismissing_changes_nothing(page, studio):
    runner, _ = studio
    set_slider(page, "#leg-accuracy", 77)
    eventually(lambda: runner.config.leg_accuracy_mm == pytest.approx(77.0), "leg accuracy 77 mm")
    asked = []

    def dismiss(dialog):
        asked.append(dialog.message)
        dialog.dismiss()

    page.once("dialog", dismiss)
    page.click("#btn-reset")
    eventually(lambda: "reset cancelled" in page.inner_text("#mocap-message"), "the cancelled reset")
    assert asked and "Reset every MoCap parameter" in asked[0]
    assert runner.config.leg_accuracy_mm == pytest.approx(77.0)
    assert page.input_value("#leg-accuracy") == "77"
    page.once("dialog", lambda dialog: dialog.accept())
    page.click("#btn-reset")
    defaults = irmocap.MocapConfig()
    eventually(lambda: runner.config.leg_accuracy_mm == pytest.approx(defaults.leg_accuracy_mm), "the defaults")
    assert runner.config.left.shoulder_elbow_mm == pytest.approx(defaults.left.shoulder_elbow_mm)
    eventually(lambda: page.input_value("#leg-accuracy") == str(int(defaults.leg_accuracy_mm)), "the panel at defaults")


def test_head_rotation_and_distance_sliders_and_copy_left_to_right(page, studio):
    runner, _ = studio
    set_slider(page, ".head-rot[data-axis='1']", 15)
    eventually(lambda: list(runner.config.head_rotation_deg) == pytest.approx([0.0, 15.0, 0.0]), "head rotation")
    # A status built before the change but arriving after its answer (the status stream and the
    # POST race) must not put the old values back into the panel -- nor into what Copy copies.
    stale = page.evaluate("({config: window.studio.lastStatus.config, version: window.studio.lastStatus.config_version})")
    set_slider(page, "#dist-left-elbow_wrist_mm", 263)
    eventually(lambda: runner.config.left.elbow_wrist_mm == pytest.approx(263.0), "left elbow-wrist distance")
    eventually(lambda: page.evaluate("window.studio.mocap.config.left.elbow_wrist_mm") == 263, "the answer shown")
    assert stale["config"]["left"]["elbow_wrist_mm"] != 263 and stale["version"] < runner.config_version
    page.evaluate("(s) => window.studio.mocap.showRunning(s.config, s.version)", stale)
    assert page.input_value("#dist-left-elbow_wrist_mm") == "263"
    assert runner.config.right.elbow_wrist_mm != pytest.approx(263.0)
    page.click("#btn-copy-lr")
    eventually(lambda: runner.config.right.elbow_wrist_mm == pytest.approx(263.0), "left copied to right")


def test_save_load_and_all_parameters(page, studio, take):
    runner, _ = studio
    folder, _ = take
    set_slider(page, "#arm-accuracy", 33)
    eventually(lambda: runner.config.arm_accuracy_mm == pytest.approx(33.0), "arm accuracy 33 mm")
    page.fill("#config-path", "saved.mocap")
    page.click("#btn-save")
    eventually(lambda: (folder / "saved.mocap").exists(), "the saved .mocap")
    assert irmocap.MocapConfig.load(folder / "saved.mocap").arm_accuracy_mm == pytest.approx(33.0)
    # Saving again asks before overwriting.
    asked = []
    page.once("dialog", lambda dialog: (asked.append(dialog.message), dialog.dismiss()))
    page.click("#btn-save")
    eventually(lambda: "not saved" in page.inner_text("#mocap-message"), "the refused overwrite")
    assert "exists" in asked[0]
    set_slider(page, "#arm-accuracy", 50)
    eventually(lambda: runner.config.arm_accuracy_mm == pytest.approx(50.0), "arm accuracy 50 mm")
    page.click("#btn-load")
    eventually(lambda: runner.config.arm_accuracy_mm == pytest.approx(33.0), "the loaded file's accuracy")
    page.fill("#config-path", "missing.mocap")
    page.click("#btn-load")
    eventually(lambda: "does not exist" in page.inner_text("#mocap-message"), "the missing file's message")
    page.click("#btn-params")
    page.wait_for_selector("#params-dialog[open]")
    listing = page.inner_text("#params-text")
    assert "arm" in listing and "33" in listing
    page.click("#btn-params-close")


def test_export_writes_into_the_takes_exports_folder_and_never_overwrites(page, studio, take):
    """The RAW export of a replayed take goes into the take's own exports/ folder (not the folder
    the studio was started from), the page says the full path, and exporting under a name that
    exists writes a new numbered file: the first stays as it was."""
    runner, _ = studio
    folder, _ = take
    exports = (folder / "rec" / "exports").resolve()
    assert page.inner_text("#export-capacity") == str(runner.raw_capture.capacity)
    assert page.inner_text("#export-folder") == str(exports)
    page.fill("#export-path", "take")
    page.fill("#export-count", "25")
    page.click("#btn-export")
    eventually(lambda: str(exports / "take.raw") in page.inner_text("#mocap-message"), "the full path on the page")
    eventually(lambda: runner.raw_capture.status["state"] == "written", "the RAW file written", timeout_s=60)
    records = irmocap.read_raw(exports / "take.raw")
    assert records.shape == (25, 20, 3)
    eventually(lambda: page.get_attribute("#export-status", "data-state") == "written", "the page showing it")
    assert str(exports / "take.raw") in page.inner_text("#export-status")
    first = (exports / "take.raw").read_bytes()

    page.fill("#export-count", "10")
    page.click("#btn-export")  # the same name again: a new file, the first one kept
    eventually(lambda: str(exports / "take-2.raw") in page.inner_text("#mocap-message"), "the numbered name")
    assert "take.raw exists" in page.inner_text("#mocap-message")
    eventually(lambda: runner.raw_capture.status["state"] == "written" and (exports / "take-2.raw").exists(),
               "the second RAW file written", timeout_s=60)
    assert irmocap.read_raw(exports / "take-2.raw").shape == (10, 20, 3)
    assert (exports / "take.raw").read_bytes() == first
    assert sorted(p.name for p in exports.iterdir()) == ["take-2.raw", "take.raw"]
    assert not list(folder.glob("*.raw")) and not list(Path.cwd().glob("take*.raw"))

    page.fill("#export-count", str(runner.raw_capture.capacity + 1))
    page.click("#btn-export")
    eventually(lambda: "do not fit" in page.inner_text("#mocap-message"), "the refused count")


def test_the_transport_pauses_seeks_and_steps(page, studio):
    runner, _ = studio
    answered = lambda: int(page.get_attribute("body", "data-transports-done") or 0)  # noqa: E731
    before = answered()
    page.click("#btn-pause")
    eventually(lambda: page.evaluate("window.studio.lastStatus.state") == "paused", "paused")
    page.fill("#seek-frame", "100")
    page.click("#btn-seek")
    eventually(lambda: answered() >= before + 2, "the pause and the seek answered")
    eventually(lambda: frame_index(page) == 100, "frame 100 shown")
    processed = runner.session.stats["frames_processed"]
    time.sleep(0.3)
    assert runner.session.stats["frames_processed"] == processed, "the pipeline ran on while paused"
    assert frame_index(page) == 100
    page.click("#btn-step")
    eventually(lambda: frame_index(page) == 101, "one step to frame 101")
    page.click("#btn-back")
    eventually(lambda: frame_index(page) == 100, "one step back to frame 100")
    screenshot(page, "ui_paused_frame100.png")
    page.select_option("#speed", "max")
    eventually(lambda: runner.session.paced is False, "unpaced replay")
    page.select_option("#speed", "0.5")
    eventually(lambda: runner.session.paced and runner.session.speed == 0.5, "half speed")
    page.click("#btn-play")
    eventually(lambda: frame_index(page) > 101 or frame_index(page) < 100, "playing again")


def test_a_joint_label_shows_on_hover(page):
    page.click("#btn-pause")  # hold the skeleton still under the mouse
    eventually(lambda: page.evaluate("window.studio.lastStatus.state") == "paused", "paused")
    time.sleep(0.2)  # the last frame in flight reaches the page
    page.click("button[data-view='front']")
    point = page.evaluate("""() => {
        const s = window.studio.scene;
        s.renderer.render(s.scene, s.camera);
        const mesh = s.joints['skullbase'];
        const v = mesh.position.clone().project(s.camera);
        const r = s.renderer.domElement.getBoundingClientRect();
        return {x: r.left + (v.x + 1) / 2 * r.width, y: r.top + (1 - v.y) / 2 * r.height, visible: mesh.visible};
    }""")
    assert point["visible"]
    page.mouse.move(point["x"], point["y"])
    page.wait_for_selector("#joint-label:not([hidden])", timeout=TIMEOUT_S * 1000)
    assert "skullbase" in page.inner_text("#joint-label")


def test_rec_records_a_session_folder_that_replays(page, studio, take):
    runner, _ = studio
    folder, _ = take
    assert page.is_enabled("#btn-record")
    asked = []
    page.once("dialog", lambda dialog: (asked.append(dialog.type), dialog.accept("rec_take")))
    page.click("#btn-record")
    eventually(lambda: runner.recording is not None and runner.recording.status["written"] >= 20, "20 frames recorded")
    assert asked == ["prompt"]
    eventually(lambda: page.get_attribute("#record-status", "data-state") == "recording", "the page showing it")
    shown = frame_index(page)
    eventually(lambda: frame_index(page) != shown, "the views updating while recording")
    page.click("#btn-record")  # stop: writes what is queued and commits the folder
    eventually(lambda: (folder / "rec_take" / "session.toml").exists(), "the committed session folder")
    status = runner.recording.status
    assert status["finished"] and not status["error"] and status["dropped"] == 0
    with irmocap.Session(source=f"replay:{folder / 'rec_take'}") as replay:
        assert sum(1 for _ in replay) == status["written"]
    eventually(lambda: page.get_attribute("#record-status", "data-state") == "finished", "the page: recorded")
    assert "recorded" in page.inner_text("#record-status")
    # The tuned configuration survived the session being reopened for the recording.
    assert runner.config.arm_accuracy_mm == pytest.approx(take[1].config().arm_accuracy_mm)
    # Recording again into the same folder is refused, and the running session keeps its RAW
    # capture (the export panel's); nothing of the refused reopening is left behind.
    capture = runner.raw_capture
    with pytest.raises(irmocap.FileError, match="rec_take"):
        runner.start_recording(folder / "rec_take")
    assert runner.raw_capture is capture and capture is not None


def test_the_token_leaves_the_address_bar_and_a_reload_keeps_working(page, studio):
    """The token came in the URL; the page keeps it for the tab and takes it out of the address
    (history, screen shares). Without it the studio answers 403 with where to find the address."""
    _, background = studio
    assert "token=" not in page.url
    page.reload()
    page.wait_for_function("document.getElementById('frame-index').dataset.frame >= 0", timeout=TIMEOUT_S * 1000)
    assert page.evaluate("window.studio.hello !== null")
    # A tab opened without the token (its storage is its own) says what to do and connects to nothing.
    fresh = page.context.browser.new_page()
    fresh.goto(background.address)
    fresh.wait_for_selector("#access-problem", timeout=TIMEOUT_S * 1000)
    assert "irmocap ui printed" in fresh.inner_text("#access-problem")
    assert fresh.evaluate("window.studio.hello") is None
    fresh.close()
