"""Debian's chromium for the browser tests (driven by PyPI playwright; no browser download).
Software rendering only: no GPU on the test machines (SwiftShader WebGL)."""

from contextlib import contextmanager
from pathlib import Path

CHROMIUM = Path("/usr/bin/chromium")
LAUNCH_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
               "--no-first-run", "--disable-sync", "--use-gl=swiftshader", "--enable-unsafe-swiftshader"]


@contextmanager
def running_studio(spec, workdir: Path):
    """A SessionRunner for `spec` playing, served by a studio on a free port: (runner, background)."""
    from irmocap.ui import BackgroundStudio, SessionRunner, StudioServer

    runner = SessionRunner(spec)
    try:
        with BackgroundStudio(StudioServer(runner, workdir=workdir), port=0) as background:
            runner.start()
            yield runner, background
    finally:
        runner.close()


def open_studio_page(playwright, url: str):
    """Headless Chromium on the studio at `url`, once the page has its hello, with the calibration
    wizard opened: (browser, page, errors), errors collecting the page's uncaught exceptions."""
    browser = playwright.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=LAUNCH_ARGS)
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.goto(url)
    page.wait_for_function("window.studio && window.studio.hello !== null", timeout=30000)
    page.click("#calibration summary")
    return browser, page, errors


SCENE_VIEWS = ("orbit", "front", "side", "top")


def scene_framing(page, view: str | None = None) -> dict:
    """The 3D view (after its `view` button, if given, and the picture drawn): per camera of the
    page's rig its centre projected by the page's three.js camera (normalised device coordinates;
    `ahead`: in front of the viewer) and its name label's box in the view's pixels; and the capture
    volume's corners, projected."""
    if view is not None:
        page.click(f"button[data-view='{view}']")
    return page.evaluate("""async () => {
        await new Promise((done) => requestAnimationFrame(() => requestAnimationFrame(done)));
        const s = window.studio.scene;
        const box = s.container.getBoundingClientRect();
        const project = (p) => {
            const v = p.clone().project(s.camera);
            return {x: v.x, y: v.y, ahead: p.clone().applyMatrix4(s.camera.matrixWorldInverse).z < 0};
        };
        const labels = {};
        for (const l of document.querySelectorAll('#scene .camera-label')) {
            const r = l.getBoundingClientRect();
            labels[l.dataset.camera] = {hidden: l.hidden || r.width === 0,
                                        label: [r.left - box.left, r.top - box.top, r.right - box.left, r.bottom - box.top]};
        }
        const volume = s.rigObjects.children.find((o) => o.box && o.box.isBox3).box;  // the Box3Helper
        const corners = [];
        for (let k = 0; k < 8; k++) {
            corners.push(new THREE.Vector3(k & 1 ? volume.max.x : volume.min.x, k & 2 ? volume.max.y : volume.min.y,
                                           k & 4 ? volume.max.z : volume.min.z));
        }
        return {
            width: box.width, height: box.height,
            cameras: window.studio.hello.cameras.map((c) => ({
                name: c.name, ...project(new THREE.Vector3(...c.center_mm)),
                ...(labels[c.name] || {hidden: true, label: [0, 0, 0, 0]})})),
            framed: corners.map(project),
        };
    }""")


def assert_every_camera_framed(page, names: list[str]) -> None:
    """In every preset view: each camera and the volume inside the picture, each camera's name
    shown inside it, near its camera, and no two names on top of each other."""
    for view in SCENE_VIEWS:
        framing = scene_framing(page, view)
        width, height = framing["width"], framing["height"]
        assert sorted(c["name"] for c in framing["cameras"]) == sorted(names), (view, framing["cameras"])
        outside = [p for p in framing["framed"] if not (p["ahead"] and abs(p["x"]) <= 1 and abs(p["y"]) <= 1)]
        assert not outside, f"{view}: {len(outside)} of the volume's 8 corners outside the picture"
        for cam in framing["cameras"]:
            assert cam["ahead"] and abs(cam["x"]) <= 1 and abs(cam["y"]) <= 1, f"{view}: outside the picture: {cam}"
        for cam in framing["cameras"]:
            left, top, right, bottom = cam["label"]
            assert not cam["hidden"] and right - left > 5, (view, cam)
            assert 0 <= left and right <= width and 0 <= top and bottom <= height, (view, cam, width, height)
            x_px, y_px = (cam["x"] + 1) / 2 * width, (1 - cam["y"]) / 2 * height
            assert left - 1 <= x_px <= right + 1, (view, cam, x_px)  # over its camera
            assert abs((top + bottom) / 2 - y_px) <= (len(names) + 1) * (bottom - top), (view, cam, y_px)
        labels = [c["label"] for c in framing["cameras"]]
        for i, a in enumerate(labels):
            for b in labels[i + 1:]:
                overlap = a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]
                assert not overlap, (view, framing["cameras"])
