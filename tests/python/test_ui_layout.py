"""The studio's layout in headless Chromium (issue 17): the session bar stays at the top while the
page scrolls, and the 3D view frames every camera -- three of them, and again after the session
changes to another rig -- with every camera's name shown in every preset view."""

from __future__ import annotations

import numpy as np
import pytest

import irmocap
from chromium import CHROMIUM, assert_every_camera_framed, open_studio_page, running_studio, scene_framing
from irmocap import simulate
from irmocap.ui import SessionSpec

playwright_sync = pytest.importorskip("playwright.sync_api", reason="playwright (PyPI) is not installed")
if not CHROMIUM.exists():
    pytest.skip("Debian chromium is not installed (apt-get install chromium)", allow_module_level=True)

FPS = 100.0
FRAMES = 30
NAMES = ["cam0", "cam1", "cam2"]


@pytest.fixture(scope="module")
def three_cameras(tmp_path_factory):
    """The synthetic actor walking before three of the thesis' cameras (spread over a 3 m arc), 0.3 s."""
    folder = tmp_path_factory.mktemp("three_cameras")
    actor = irmocap.SyntheticActor()
    poses = [actor.pose("walking", f / FPS) for f in range(FRAMES)]
    rig = simulate.thesis_rig(3)
    irmocap.render_session(folder / "rec", rig, np.stack([p["markers_mm"] for p in poses]), FPS,
                           marker_names=poses[0]["labels"])
    return folder, rig


@pytest.fixture(scope="module")
def studio(three_cameras):
    folder, _ = three_cameras
    with running_studio(SessionSpec(source=folder / "rec"), folder) as (runner, background):
        yield runner, background


@pytest.fixture(scope="module")
def page(studio):
    _, background = studio
    with playwright_sync.sync_playwright() as p:
        browser, page, errors = open_studio_page(p, background.url)  # (the calibration wizard open: a long page)
        page.wait_for_function("document.getElementById('scene').dataset.frame >= 0", timeout=30000)
        yield page
        assert not errors, f"JavaScript errors on the page: {errors}"
        browser.close()


def test_the_session_bar_stays_at_the_top_when_the_page_scrolls(page):
    page.set_viewport_size({"width": 1400, "height": 600})
    try:
        page.evaluate("window.scrollTo(0, document.documentElement.scrollHeight)")
        page.wait_for_function("window.scrollY > 200")
        box = page.locator("#session-bar").bounding_box()
        assert box is not None and box["y"] == 0 and box["height"] > 20, box
        assert page.is_visible("#btn-start")
        # On top of what scrolls under it: the element at the bar's middle is the bar's.
        inside = page.evaluate("""() => { const r = document.getElementById('session-bar').getBoundingClientRect();
            return document.getElementById('session-bar').contains(document.elementFromPoint(r.left + 5, r.top + r.height / 2)); }""")
        assert inside
    finally:
        page.evaluate("window.scrollTo(0, 0)")
        page.set_viewport_size({"width": 1400, "height": 900})


def test_three_cameras_are_framed_with_their_names_in_every_view(page):
    assert_every_camera_framed(page, NAMES)


def test_the_view_is_framed_again_when_the_session_changes_rig(page, studio, three_cameras, tmp_path):
    """The rig moved 4 m aside (the room's origin put elsewhere): the page's new hello reframes the
    view on the cameras where they now are, even after the user moved the view."""
    runner, background = studio
    folder, rig = three_cameras
    offset = np.array([-4000.0, 3000.0, 0.0])
    moved = irmocap.Rig([irmocap.Camera(c.name, c.model, np.asarray(c.rotation),
                                        np.asarray(c.translation) - np.asarray(c.rotation) @ offset) for c in rig.cameras])
    moved.save(tmp_path / "moved.toml")
    page.click("button[data-view='front']")
    box = page.locator("#scene canvas").bounding_box()
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.mouse.down()
    page.mouse.move(box["x"] + box["width"] / 2 + 150, box["y"] + box["height"] / 2 + 60, steps=5)
    page.mouse.up()  # the user turned the view

    runner.use_rig(tmp_path / "moved.toml")
    background._loop.call_soon_threadsafe(background.server._announce_hello)  # as a saved rig put to use does
    page.wait_for_function(f"window.studio.hello.cameras[0].center_mm[1] > {rig[0].center[1] + 2000}")
    centres = page.evaluate("window.studio.hello.cameras.map((c) => c.center_mm)")
    np.testing.assert_allclose(centres, [np.asarray(c.center) + offset for c in rig.cameras], atol=1.0)
    # Framed at once, from the side the user had chosen (the front), before any button is pressed.
    assert page.evaluate("window.studio.scene.view") == "front"
    framing = scene_framing(page)
    outside = [p for p in framing["framed"] + framing["cameras"] if not (p["ahead"] and abs(p["x"]) <= 1 and abs(p["y"]) <= 1)]
    assert not outside and not any(c["hidden"] for c in framing["cameras"]), framing
    assert_every_camera_framed(page, NAMES)
