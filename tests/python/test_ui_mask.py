"""The studio's mask step (issue 15, item 4): with the volume empty, the calibration wizard learns
each camera's static reflections from the running session, saves them with the rig, the session
runs on it (the detector ignores them) and the camera views draw them. A volume that is not empty
is refused with the reason."""

from __future__ import annotations

import time

import numpy as np
import pytest

import irmocap
from chromium import CHROMIUM, open_studio_page
from irmocap import simulate
from irmocap.ui import BackgroundStudio, SessionRunner, SessionSpec, StudioServer
from irmocap.ui.calibration_wizard import CalibrationWizard
from irmocap.ui.mask_collector import MASK_FRAMES
from test_ui_calibration import post

FPS = 100.0


def reflections() -> irmocap.SyntheticOptions:
    return irmocap.SyntheticOptions(glints_per_camera=5, strobes_per_camera=2, hot_pixels_per_camera=8, seed=4)


@pytest.fixture(scope="module")
def empty_volume(tmp_path_factory):
    """The thesis' two cameras looking at an empty volume with static reflections, 1.5 s."""
    root = tmp_path_factory.mktemp("empty_volume")
    rig = simulate.thesis_rig(2)
    irmocap.render_session(root / "empty", rig, np.full((150, 1, 3), np.nan), FPS, reflections())
    return root / "empty"


def play_to_the_end(runner: SessionRunner) -> None:
    runner.start()
    deadline = time.monotonic() + 60
    while not runner.session.finished and time.monotonic() < deadline:
        time.sleep(0.02)
    time.sleep(0.2)  # the last frames through the callback queue


def reflections_in(folder):
    truth = simulate.load_truth(folder)
    return truth.blobs[(truth.blobs["marker"] == -1) & (truth.blobs["frame"] == 0)]


def test_the_wizard_learns_the_mask_and_the_session_runs_on_it(empty_volume, tmp_path):
    runner = SessionRunner(SessionSpec(source=empty_volume, loop=False))
    try:
        wizard = CalibrationWizard(runner)
        state = wizard.mask_start()
        assert state["mask"]["collecting"] and state["mask"]["target_frames"] == MASK_FRAMES
        play_to_the_end(runner)
        mask = wizard.status()["mask"]
        assert not mask["collecting"] and mask["error"] is None, mask
        assert mask["frames"] == MASK_FRAMES and mask["empty_frames"] == MASK_FRAMES
        assert [c["name"] for c in mask["cameras"]] == ["cam0", "cam1"]
        assert all(c["regions"] >= 7 and 0 < c["percent"] < 1.0 and c["moving_spots"] == 0 for c in mask["cameras"])
        _, before = runner.latest()
        assert len(before.blobs(0)["pixel"]) >= 7  # the reflections, before the mask is used
        del before

        state = wizard.save(tmp_path / "masked", overwrite=False, use=True)
        assert state["in_use"] == str(tmp_path / "masked.toml")
        assert not (tmp_path / "masked.report.json").exists()  # no calibration: the rig alone
        saved = irmocap.Rig.load(tmp_path / "masked.toml")
        for g in reflections_in(empty_volume):
            rects = saved[int(g["camera"])].mask
            x, y = round(g["u_px"]), round(g["v_px"])
            assert np.any((rects[:, 0] <= x) & (x <= rects[:, 2]) & (rects[:, 1] <= y) & (y <= rects[:, 3])), g
        assert len(runner.rig[1].mask) == len(saved[1].mask)
        play_to_the_end(runner)
        _, after = runner.latest()
        assert all(len(after.blobs(c)["pixel"]) == 0 for c in range(2)), "the masked reflections are still detected"
        del after
    finally:
        runner.close()


def test_the_mask_step_refuses_a_volume_that_is_not_empty(tmp_path):
    rig = simulate.thesis_rig(2)
    markers = irmocap.simulate_wand_session(rig, volume_half_size_mm=(900.0, 900.0, 600.0), num_frames=120, seed=3)[1]
    irmocap.render_session(tmp_path / "wave", rig, markers, FPS, reflections())
    runner = SessionRunner(SessionSpec(source=tmp_path / "wave", loop=False))
    try:
        wizard = CalibrationWizard(runner)
        wizard.mask_start()
        play_to_the_end(runner)
        mask = wizard.status()["mask"]
        assert mask["cameras"] is None
        assert "only 0 of 100 frames show the empty volume" in mask["error"], mask
        with pytest.raises(ValueError, match="no calibration to save"):
            wizard.save(tmp_path / "rig", overwrite=False)
        assert wizard.mask_clear()["mask"] is None
    finally:
        runner.close()


def test_the_mask_step_in_the_browser_draws_the_mask_in_the_camera_views(empty_volume, tmp_path):
    playwright_sync = pytest.importorskip("playwright.sync_api", reason="playwright (PyPI) is not installed")
    if not CHROMIUM.exists():
        pytest.skip("Debian chromium is not installed (apt-get install chromium)")
    runner = SessionRunner(SessionSpec(source=empty_volume, loop=False))
    try:
        with BackgroundStudio(StudioServer(runner, workdir=tmp_path), port=0) as background:
            code, answer = post(background.api("api/calibration"), {"action": "mask_clear"}, background.server.token)
            assert code == 200 and answer["mask"] is None
            with playwright_sync.sync_playwright() as p:
                browser, page, errors = open_studio_page(p, background.url)
                page.click("#btn-mask-learn")
                page.wait_for_function("document.getElementById('calib-mask').dataset.state === 'collecting'")
                page.click("#btn-start")
                page.wait_for_function("document.getElementById('calib-mask').dataset.state === 'learnt'", timeout=60000)
                rows = page.eval_on_selector_all("#mask-table tbody tr", "rows => rows.map(r => r.cells[0].textContent)")
                assert rows == ["cam0", "cam1"]
                assert page.is_visible("#calib-save-row")
                page.fill("#calib-path", "masked")
                page.click("#btn-calib-save")
                page.wait_for_function("document.getElementById('calib-message').textContent.includes('rig saved')")
                assert (tmp_path / "masked.toml").exists()
                page.wait_for_function("window.studio.hello.cameras[0].mask.length > 0")
                page.click("#btn-start")
                page.wait_for_function("Number(document.getElementById('camera-0').dataset.masked) > 0", timeout=30000)
                browser.close()
            assert errors == []
    finally:
        runner.close()
