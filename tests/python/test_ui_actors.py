"""The studio with several actors (issue 20: `irmocap ui --actor a=... --actor b=...`), in headless
Chromium: the 3D view draws both actors, each in its own colour with its name over its own head;
the MoCap panel tunes the actor chosen in its selector (each one's configuration from its own
.mocap), and the API refuses an actor the session does not have and a request without the token."""

from __future__ import annotations

import json
import time
import urllib.error
import urllib.request

import pytest

from chromium import CHROMIUM, LAUNCH_ARGS, running_studio
from duet_scene import write_duet

playwright_sync = pytest.importorskip("playwright.sync_api", reason="playwright (PyPI) is not installed")
if not CHROMIUM.exists():
    pytest.skip("Debian chromium is not installed (apt-get install chromium)", allow_module_level=True)

import irmocap  # noqa: E402
from irmocap.ui import SessionSpec  # noqa: E402
from irmocap.ui.access import TOKEN_HEADER  # noqa: E402

FPS = 60.0
FRAMES = 60
TIMEOUT_S = 30.0
B_ARM_ACCURACY_MM = 42.0  # b's own .mocap differs from a's here, so the panel must show each one's


def eventually(condition, what: str, timeout_s: float = TIMEOUT_S, every_s: float = 0.05):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(every_s)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


@pytest.fixture(scope="module")
def duet(tmp_path_factory):
    folder = tmp_path_factory.mktemp("ui_duet")
    write_duet(folder, FRAMES, FPS, cameras=3)
    b = irmocap.MocapConfig.load(folder / "b.mocap")
    b.arm_accuracy_mm = B_ARM_ACCURACY_MM
    b.save(folder / "b.mocap")
    return folder


@pytest.fixture(scope="module")
def studio(duet):
    actors = (("a", duet / "a.toml", duet / "a.mocap"), ("b", duet / "b.toml", duet / "b.mocap"))
    with running_studio(SessionSpec(source=duet / "rec", actors=actors, speed=0.5), duet) as (runner, background):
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
        page.wait_for_function("document.getElementById('frame-index').dataset.frame >= 0", timeout=TIMEOUT_S * 1000)
        yield page
        assert not errors, f"JavaScript errors on the page: {errors}"
        browser.close()


# Per actor: its label (text, colour, box), where its top joint lands in the picture, how many of
# its joints the view shows, its joints' material colour, and how many pixels of the picture are
# its bones' colour (the bones are unlit lines: drawn in exactly that colour).
ACTORS_DRAWN_JS = """async () => {
    const s = window.studio.scene;
    s.setView('front');
    await new Promise((done) => requestAnimationFrame(() => requestAnimationFrame(done)));
    s.renderer.render(s.scene, s.camera);
    const canvas = s.renderer.domElement;
    const copy = document.createElement('canvas');
    copy.width = canvas.width; copy.height = canvas.height;
    const ctx = copy.getContext('2d');
    ctx.drawImage(canvas, 0, 0);
    const pixels = ctx.getImageData(0, 0, copy.width, copy.height).data;
    const box = s.container.getBoundingClientRect();
    return s.actors.map((a) => {
        const c = new THREE.Color(a.colour);
        const rgb = [c.r, c.g, c.b].map((v) => Math.round(v * 255));
        let count = 0;
        for (let i = 0; i < pixels.length; i += 4) {
            if (Math.abs(pixels[i] - rgb[0]) <= 2 && Math.abs(pixels[i + 1] - rgb[1]) <= 2 &&
                Math.abs(pixels[i + 2] - rgb[2]) <= 2) count++;
        }
        const r = a.label.getBoundingClientRect();
        const v = a.top ? a.top.clone().project(s.camera) : null;
        return {
            name: a.name, colour: a.colour, bone_pixels: count,
            joints: Object.values(a.joints).filter((m) => m.visible).length,
            joint_colour: '#' + a.joints['skullbase'].material.color.getHexString(),
            label: {text: a.label.textContent, hidden: a.label.hidden, colour: getComputedStyle(a.label).color,
                    x: (r.left + r.right) / 2 - box.left, bottom: r.bottom - box.top, width: r.width},
            top: v ? {x: (v.x + 1) / 2 * box.width, y: (1 - v.y) / 2 * box.height} : null,
        };
    });
}"""


def test_the_3d_view_draws_every_actor_in_its_colour_with_its_name(page, studio):
    eventually(lambda: page.get_attribute("#scene", "data-actors") == "2", "both actors drawn in the 3D view")
    frame = page.evaluate("window.studio.lastFrame")
    assert [s["name"] for s in frame["skeletons"]] == ["a", "b"]
    assert all(s["num_set"] >= 15 for s in frame["skeletons"]), frame["skeletons"]
    hello = page.evaluate("window.studio.hello")
    assert [a["name"] for a in hello["actors"]] == ["a", "b"]
    page.click("#btn-pause")  # hold both still while the picture is read
    eventually(lambda: page.evaluate("window.studio.lastStatus.state") == "paused", "paused")
    time.sleep(0.3)
    drawn = page.evaluate(ACTORS_DRAWN_JS)
    assert [a["name"] for a in drawn] == ["a", "b"]
    assert drawn[0]["colour"] != drawn[1]["colour"]
    for actor in drawn:
        assert actor["joints"] >= 15, actor
        assert actor["joint_colour"] == actor["colour"], actor
        assert actor["bone_pixels"] > 50, f"{actor['name']}'s bones are not in the picture in its colour: {actor}"
        label = actor["label"]
        assert label["text"] == actor["name"] and not label["hidden"] and label["width"] > 3, actor
        # The name stands over its own actor's head (the two stand 1 m apart, far more than a label).
        assert actor["top"] is not None
        assert abs(label["x"] - actor["top"]["x"]) <= 2, actor
        assert abs(label["bottom"] - actor["top"]["y"]) <= 2, actor
    assert abs(drawn[0]["label"]["x"] - drawn[1]["label"]["x"]) > 40, drawn
    assert drawn[0]["label"]["colour"] != drawn[1]["label"]["colour"]
    # The camera views draw each actor's bones in its colour too.
    bones = [json.loads(b) for b in page.eval_on_selector_all("#cameras canvas", "cs => cs.map((c) => c.dataset.bones)")]
    for actor in drawn:
        assert max(b.get(actor["colour"], 0) for b in bones) >= 10, (actor["name"], bones)
    page.click("#btn-play")


def set_slider(page, selector: str, value: float) -> None:
    page.eval_on_selector(selector, "(el, v) => { el.value = v; el.dispatchEvent(new Event('input')); }", value)


def test_the_mocap_panel_tunes_the_chosen_actor_only(page, studio, duet):
    runner, _ = studio
    assert page.is_visible("#actor-select")
    assert page.eval_on_selector_all("#actor-select option", "os => os.map((o) => o.value)") == ["a", "b"]
    own_a = irmocap.MocapConfig.load(duet / "a.mocap").arm_accuracy_mm
    assert own_a != B_ARM_ACCURACY_MM
    page.select_option("#actor-select", "a")
    eventually(lambda: page.input_value("#arm-accuracy") == str(int(own_a)), "a's own accuracy shown")
    # b's panel shows b's own configuration (from b.mocap), and its file.
    page.select_option("#actor-select", "b")
    eventually(lambda: page.input_value("#arm-accuracy") == str(int(B_ARM_ACCURACY_MM)), "b's own accuracy shown")
    assert page.input_value("#config-path").endswith("b.mocap")
    assert page.get_attribute("#mocap-panel", "data-actor") == "b"
    # A change reaches b's fitter only.
    set_slider(page, "#arm-accuracy", 90)
    eventually(lambda: runner.config_of("b").arm_accuracy_mm == pytest.approx(90.0), "b's new accuracy")
    assert runner.config_of("a").arm_accuracy_mm == pytest.approx(own_a)
    eventually(lambda: "(b)" in page.inner_text("#mocap-message"), "the panel saying whom it changed")
    # The session now runs with it: both actors still fitted in the frames after the change.
    done = runner.session.stats["frames_processed"]
    eventually(lambda: runner.session.stats["frames_processed"] > done + 5
               and page.get_attribute("#scene", "data-actors") == "2", "both actors after the change")
    # Back to a: its controls show a's configuration, untouched.
    page.select_option("#actor-select", "a")
    eventually(lambda: page.input_value("#arm-accuracy") == str(int(own_a)), "a's accuracy again")
    page.select_option("#actor-select", "b")
    eventually(lambda: page.input_value("#arm-accuracy") == "90", "b's changed accuracy kept")
    # All parameters: the chosen actor's listing.
    page.click("#btn-params")
    page.wait_for_selector("#params-dialog[open]")
    assert "90" in page.inner_text("#params-text")
    page.click("#btn-params-close")
    # Several actors: no RAW export (one actor's format), and the panel says what to use instead.
    assert page.is_hidden("#export-section") and page.is_visible("#export-several")


def post(background, path: str, body: dict, token: bool = True) -> tuple[int, dict]:
    headers = {"Content-Type": "application/json", **({TOKEN_HEADER: background.server.token} if token else {})}
    req = urllib.request.Request(background.api(path), data=json.dumps(body).encode(), headers=headers, method="POST")
    try:
        with urllib.request.urlopen(req, timeout=30) as response:
            return response.status, json.loads(response.read())
    except urllib.error.HTTPError as error:
        return error.code, json.loads(error.read())


def test_the_api_names_the_actors_and_keeps_its_access_control(studio):
    runner, background = studio
    code, answer = post(background, "/api/config", {"actor": "zoe", "changes": {"arm_accuracy_mm": 50}})
    assert code == 400 and "no actor 'zoe'" in answer["error"] and "a, b" in answer["error"]
    code, answer = post(background, "/api/config", {"actor": 3, "changes": {}})
    assert code == 400 and "actor" in answer["error"]
    code, answer = post(background, "/api/config", {"actor": "a", "changes": {"leg_accuracy_mm": 61}}, token=False)
    assert code == 403 and runner.config_of("a").leg_accuracy_mm != pytest.approx(61.0)
    code, answer = post(background, "/api/config", {"actor": "a", "changes": {"leg_accuracy_mm": 61}})
    assert code == 200 and answer["configs"]["a"]["leg_accuracy_mm"] == pytest.approx(61.0)
    assert runner.config_of("a").leg_accuracy_mm == pytest.approx(61.0)
    code, answer = post(background, "/api/export", {"path": "x.raw", "count": 5})
    assert code == 400 and "irmocap export" in answer["error"]
    # The listing of an actor the session does not have: refused, naming the actors.
    req = urllib.request.Request(background.api("/api/config/listing?actor=zoe"), headers=background.headers)
    with pytest.raises(urllib.error.HTTPError) as refused:
        urllib.request.urlopen(req, timeout=30)
    assert refused.value.code == 400 and "a, b" in json.loads(refused.value.read())["error"]
