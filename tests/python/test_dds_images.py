"""Issue 18, item 1: camera images on demand at a low rate. A solver that opens dds:...&images=N asks the
nodes for their cameras' images; each node sends at most min(N, its --max-image-hz) a second of a camera,
and the set's FrameContext.image(c) is then that frame's image, bit for bit the recorded one, while the
blobs stay the node's (the same as in the sets without an image). Without images=N no image is sent."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest

import irmocap
from irmocap import simulate

from dds_helpers import dds_built, private_domain, sets_dropped_by_node, start_node, use_loopback

pytestmark = pytest.mark.skipif(not dds_built(), reason="built without Cyclone DDS (IRMOCAP_WITH_DDS=OFF)")

FPS = 100.0
FRAMES = 200  # 2 s paced


@pytest.fixture(scope="module")
def take(tmp_path_factory) -> Path:
    actor = irmocap.SyntheticActor()
    poses = [actor.pose("walking", (f % 100) / FPS) for f in range(FRAMES)]
    folder = tmp_path_factory.mktemp("dds_images") / "rec"
    irmocap.render_session(folder, simulate.thesis_rig(2, width=160, height=120, focal_px=155.0),
                           np.stack([p["markers_mm"] for p in poses]), FPS)
    return folder


def recorded(take: Path) -> dict:
    """Per mid-exposure time of camera 0: the recorded images and the 2D blobs found in them."""
    out = {}
    with irmocap.Session(source=f"replay:{take}", predict=False) as s:
        for fc in s:
            out[int(fc.timestamps_ns[0])] = ([fc.image(c).copy() for c in range(2)],
                                             [m.copy() for m in fc.markers2d])
    return out


def solve_with_nodes(take: Path, monkeypatch, domain: int, images: str, cam1_cap: str) -> tuple[list, dict, list]:
    env = use_loopback(monkeypatch)
    spec = f"dds:domain={domain}?cameras=cam0,cam1&fps={FPS:g}{images}&start_ms=20000&wait_ms=5000&loss_ms=10000"
    rig = take / "rig.toml"
    frames = []
    with irmocap.Session(source=spec, rig=str(rig), predict=False) as s:
        nodes = [start_node(env, f"replay:{take}", rig, domain, ["cam0"], "--wait-s", "20", "--paced"),
                 start_node(env, f"replay:{take}", rig, domain, ["cam1"], "--wait-s", "20", "--paced",
                            "--max-image-hz", cam1_cap)]
        try:
            for fc in s:
                frames.append((time.monotonic(), int(fc.timestamps_ns[0]),
                               [None if fc.image(c) is None else fc.image(c).copy() for c in range(2)],
                               [m.copy() for m in fc.markers2d]))
            stats = s.stats
        finally:
            outputs = [node.communicate(timeout=30)[0] for node in nodes]
    for node, output in zip(nodes, outputs):
        assert node.returncode == 0, output
    return frames, stats, outputs


def assert_every_set_came_or_was_dropped(frames: list, stats: dict, outputs: list) -> None:
    """Every frame set reached the solver but those a node's paced source reported dropped (a starved
    machine: the CI saw 195 of 200 once)."""
    dropped = sum(sets_dropped_by_node(output) for output in outputs)
    assert FRAMES - dropped <= len(frames) <= FRAMES and dropped <= 10, (len(frames), dropped, stats, outputs)


def test_a_node_sends_the_images_asked_for_at_most_at_its_rate(take, monkeypatch) -> None:
    want = recorded(take)
    frames, stats, outputs = solve_with_nodes(take, monkeypatch, private_domain() + 5, "&images=4", "2")
    assert_every_set_came_or_was_dropped(frames, stats, outputs)
    with_images = [[f for f in frames if f[2][c] is not None] for c in range(2)]
    span_s = (frames[-1][1] - frames[0][1]) * 1e-9
    # cam0: asked 4 a second (its node allows 5); cam1: its node allows 2 a second.
    for c, rate in ((0, 4.0), (1, 2.0)):
        count = len(with_images[c])
        assert 2 <= count <= rate * span_s + 1, (c, count, span_s)
        # The frames that carry an image, in the take's time: no closer than the rate allows (the node
        # limits by its clock when it publishes: a node running late shifts them a little).
        times = [t * 1e-9 for _, t, *_ in with_images[c]]
        assert all(b - a > 0.7 / rate for a, b in zip(times, times[1:])), (c, np.diff(times))
    for _, timestamp, images, blobs in frames:
        want_images, want_blobs = want[timestamp]
        for c in range(2):
            assert blobs[c].tobytes() == want_blobs[c].tobytes(), "a node's blobs differ from the replay's"
            if images[c] is not None:
                assert images[c].shape == (120, 160) and np.array_equal(images[c], want_images[c]), \
                    "an image is not its frame's"
    assert stats["source_late_images"] <= 4, stats  # an image retransmitted after its set went out (loaded machine)
    assert stats["source_rejected_images"] == 0, stats


def test_no_image_is_sent_unless_asked(take, monkeypatch) -> None:
    frames, stats, outputs = solve_with_nodes(take, monkeypatch, private_domain() + 6, "", "5")
    assert_every_set_came_or_was_dropped(frames, stats, outputs)
    assert not [f for f in frames if f[2][0] is not None or f[2][1] is not None]


async def _first_frame_with_images(url: str, origin: str, cameras: int, timeout_s: float = 60.0) -> dict:
    """The first frame message over the studio's websocket in which every camera has an image."""
    import asyncio

    import aiohttp

    deadline = asyncio.get_running_loop().time() + timeout_s
    seen = []  # per frame message: which cameras had an image
    async with aiohttp.ClientSession() as http:
        async with http.ws_connect(url, origin=origin, max_msg_size=1 << 24) as ws:
            while asyncio.get_running_loop().time() < deadline:
                message = json.loads((await ws.receive(timeout=30)).data)
                if message["type"] == "frame":
                    seen.append([bool(c["image"]) for c in message["cameras"][:cameras]])
                    if all(seen[-1]):
                        return message
    raise AssertionError(f"no frame with every camera's image: {len(seen)} frames, {seen[-5:]}")


def test_the_studio_runs_on_camera_nodes_and_shows_their_images(take, monkeypatch, tmp_path) -> None:
    """`irmocap ui dds:...` (SessionRunner + StudioServer, as the command builds them) asks the nodes for
    images and serves frames with each camera's image and the nodes' blobs; without --rig it is refused."""
    import asyncio

    from click.testing import CliRunner

    from irmocap.cli import main
    from irmocap.ui import BackgroundStudio, SessionRunner, SessionSpec, StudioServer
    from irmocap.ui.runner import DDS_IMAGES_HZ, source_spec

    env = use_loopback(monkeypatch)
    domain = private_domain() + 8
    rig = take / "rig.toml"
    # The nodes are paced each from its own start (no shared clock): the sets wait for the later one.
    spec = f"dds:domain={domain}?cameras=cam0,cam1&fps={FPS:g}&start_ms=20000&wait_ms=5000&loss_ms=10000"
    refused = CliRunner().invoke(main, ["ui", spec, "--port", "0"])
    assert refused.exit_code != 0 and "needs --rig" in refused.output, refused.output
    assert source_spec(spec) == (f"{spec}&images={DDS_IMAGES_HZ}", None)  # the studio asks for images
    assert source_spec(f"{spec}&images=0") == (f"{spec}&images=0", None)  # unless told otherwise
    # 10 a second here (the default 2 would be 4 or 5 in the 2 s take: a loaded machine's callback
    # queue may drop every frame of a camera that has one).
    runner = SessionRunner(SessionSpec(source=f"{spec}&images=10", rig=rig))
    nodes = []
    try:
        with BackgroundStudio(StudioServer(runner, workdir=tmp_path), port=0) as background:
            runner.start()
            nodes = [start_node(env, f"replay:{take}", rig, domain, [camera], "--wait-s", "20", "--paced",
                                "--max-image-hz", "10") for camera in ("cam0", "cam1")]
            ws = background.api("ws").replace("http://", "ws://") + f"?token={background.server.token}"
            try:
                frame = asyncio.run(_first_frame_with_images(ws, f"http://127.0.0.1:{background.port}", 2))
            except AssertionError as error:
                stats = runner.session.stats
                outputs = [node.communicate(timeout=30)[0] for node in nodes]
                raise AssertionError(f"{error}; {stats}; {outputs}") from None
    finally:
        runner.close()
        for node in nodes:
            if node.poll() is None:
                node.terminate()
                node.wait(timeout=30)
    for camera in frame["cameras"]:
        assert camera["image"].startswith("data:image/jpeg;base64,") and camera["blobs"], camera["name"]
