"""The studio refuses what a hostile web page or a DNS-rebinding name would send (issue 16, item 1).

Any page in the user's browser can POST to 127.0.0.1 and open WebSockets to it; a rebound name
reaches it with a foreign Host. Each test sends what such a page would and checks the refusal,
and that nothing happened (no file written, the transport untouched).
"""

from __future__ import annotations

import asyncio
import json
import os
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import aiohttp
import pytest

import irmocap
from irmocap.ui import BackgroundStudio, SessionRunner, SessionSpec, StudioServer
from irmocap.ui.access import TOKEN_HEADER, check_bind_address, confine_path

GET_PATHS = ["/api/state", "/api/config/listing", "/api/calibration", "/api/calibration/coverage.png"]
POST_PATHS = ["/api/transport", "/api/config", "/api/config/reset", "/api/config/load", "/api/config/save",
              "/api/export", "/api/record", "/api/calibration"]


@pytest.fixture(scope="module")
def studio(small_session, tmp_path_factory):
    root = tmp_path_factory.mktemp("access")
    actor = irmocap.SyntheticActor()
    irmocap.save_models(root / "models.toml", actor.models())
    actor.config().save(root / "actor.mocap")
    workdir = root / "studio"
    workdir.mkdir()
    outside = root / "outside"
    outside.mkdir()
    (outside / "secret.mocap").write_text("not for the studio\n")
    (workdir / "link").symlink_to(outside, target_is_directory=True)
    (workdir / "out").symlink_to(outside / "planted")  # dangling links: writing them would write outside
    (workdir / "out.mocap").symlink_to(outside / "planted.mocap")
    (workdir / "out.raw").symlink_to(outside / "planted.raw")  # the RAW export adds .raw
    runner = SessionRunner(SessionSpec(source=small_session, models=root / "models.toml", mocap=root / "actor.mocap",
                                       speed=0.25))
    # The RAW exports go into the same folder here: its planted links test their confinement too.
    with BackgroundStudio(StudioServer(runner, workdir=workdir, exports_dir=workdir), port=0) as background:
        runner.start()
        yield runner, background, workdir, outside
    runner.close()


def request(background, method: str, path: str, body: dict | None = None, token: str | None = "right",
            headers: dict | None = None, content_type: str = "application/json") -> tuple[int, bytes]:
    all_headers = dict(headers or {})
    if token == "right":
        all_headers[TOKEN_HEADER] = background.server.token
    elif token is not None:
        all_headers[TOKEN_HEADER] = token
    data = None
    if method == "POST":
        data = json.dumps(body or {}).encode()
        all_headers["Content-Type"] = content_type
    req = urllib.request.Request(background.api(path), data=data, headers=all_headers, method=method)
    try:
        with urllib.request.urlopen(req, timeout=30) as response:
            return response.status, response.read()
    except urllib.error.HTTPError as error:
        return error.code, error.read()


def test_the_page_and_every_api_refuse_a_missing_or_wrong_token(studio):
    _, background, _, _ = studio
    for path in GET_PATHS:
        assert request(background, "GET", path, token=None)[0] == 403, path
        assert request(background, "GET", path, token="x" * 43)[0] == 403, path
    for path in POST_PATHS:
        code, body = request(background, "POST", path, {"action": "stop"}, token=None)
        assert code == 403, path
        assert "token" in json.loads(body)["error"]
    code, page = request(background, "GET", "/api/nothing-here", token=None)
    assert code == 403 and b"irmocap ui" in page and b"token" in page  # says where the right address is
    # With the token the state is served; the token in the query works too.
    assert request(background, "GET", "/api/state")[0] == 200
    assert request(background, "GET", f"/api/state?token={background.server.token}", token=None)[0] == 200
    # The page, its code and three.js carry no data: served without the token (the page finds its
    # token in its address, and says what to do when it has none: test_ui_browser).
    assert request(background, "GET", "/", token=None)[0] == 200
    assert request(background, "GET", "/static/access.js", token=None)[0] == 200
    assert request(background, "GET", "/", token=None, headers={"Host": "attacker.example"})[0] == 403


def test_a_foreign_host_is_refused_even_with_the_token(studio):
    """DNS rebinding: attacker.example resolves to 127.0.0.1, the browser sends its name."""
    _, background, _, _ = studio
    port = background.port
    for host in (f"attacker.example:{port}", "attacker.example", f"127.0.0.1:{port + 1}", f"localhost.evil:{port}"):
        code, body = request(background, "GET", "/api/state", headers={"Host": host})
        assert code == 403, host
        assert "Host" in json.loads(body)["error"]
    for host in (f"127.0.0.1:{port}", f"localhost:{port}"):
        assert request(background, "GET", "/api/state", headers={"Host": host})[0] == 200, host


def test_a_foreign_origin_is_refused_and_the_transport_stays_as_it_was(studio):
    runner, background, _, _ = studio
    runner.play()
    port = background.port
    for origin in ("http://attacker.example", "null", f"http://127.0.0.1:{port + 1}", f"https://127.0.0.1:{port}"):
        code, _ = request(background, "POST", "/api/transport", {"action": "pause"}, headers={"Origin": origin})
        assert code == 403, origin
    time.sleep(0.2)
    assert runner.status()["state"] == "playing"
    own = request(background, "POST", "/api/transport", {"action": "pause"},
                  headers={"Origin": f"http://127.0.0.1:{port}", "Host": f"127.0.0.1:{port}"})
    assert own[0] == 200
    assert runner.status()["state"] == "paused"
    runner.play()


def test_only_json_bodies_are_taken(studio):
    """A text/plain or form POST needs no CORS preflight: it is refused before it is read."""
    runner, background, _, _ = studio
    runner.play()
    for content_type in ("text/plain", "application/x-www-form-urlencoded", "multipart/form-data; boundary=x"):
        code, body = request(background, "POST", "/api/transport", {"action": "pause"}, content_type=content_type)
        assert code == 415, content_type
        assert "application/json" in json.loads(body)["error"]
    assert runner.status()["state"] == "playing"


async def _open_socket(url: str, origin: str | None) -> tuple[int, str]:
    """(handshake status, type of the first message or the refusal's body)."""
    async with aiohttp.ClientSession() as http:
        try:
            async with http.ws_connect(url, origin=origin, timeout=aiohttp.ClientWSTimeout(ws_receive=30)) as ws:
                message = await ws.receive(timeout=30)
                return 101, json.loads(message.data)["type"]
        except aiohttp.WSServerHandshakeError as error:
            return error.status, error.message


def test_the_websocket_needs_the_token_and_the_studios_origin(studio):
    _, background, _, _ = studio
    ws = background.api("ws").replace("http://", "ws://")
    token = background.server.token
    own = f"http://127.0.0.1:{background.port}"
    assert asyncio.run(_open_socket(ws, own))[0] == 403
    assert asyncio.run(_open_socket(ws + "?token=wrong", own))[0] == 403
    assert asyncio.run(_open_socket(f"{ws}?token={token}", "http://attacker.example"))[0] == 403
    assert asyncio.run(_open_socket(f"{ws}?token={token}", own)) == (101, "hello")


BAD_PATHS = ["/tmp/irmocap-studio-escape", "~/irmocap-studio-escape", "../outside/escape", "link/escape",
             "sub/../../escape", "out"]


def test_no_request_writes_outside_the_studios_folder(studio):
    runner, background, workdir, outside = studio
    home_file = Path.home() / "irmocap-studio-escape.mocap"
    actions = [("/api/config/save", lambda p: {"path": p}), ("/api/export", lambda p: {"path": p, "count": 2}),
               ("/api/record", lambda p: {"action": "start", "path": p, "frames": 2}),
               ("/api/config/load", lambda p: {"path": p})]
    for path, make_body in actions:
        for bad in BAD_PATHS:
            code, body = request(background, "POST", path, make_body(bad))
            assert code == 400, (path, bad)
            folder = "the exports folder" if path == "/api/export" else "the studio's folder"
            assert folder in json.loads(body)["error"], (path, bad)
    assert sorted(p.name for p in outside.iterdir()) == ["secret.mocap"]
    assert not Path("/tmp/irmocap-studio-escape").exists() and not Path("/tmp/irmocap-studio-escape.mocap").exists()
    assert not home_file.exists() and not (Path.home() / "irmocap-studio-escape").exists()
    assert runner.recording is None
    # Whether a file exists outside is not told: the same refusal for a file that is there and one that is not.
    there = json.loads(request(background, "POST", "/api/config/load", {"path": str(outside / "secret.mocap")})[1])
    absent = json.loads(request(background, "POST", "/api/config/load", {"path": str(outside / "absent.mocap")})[1])
    assert there["error"].replace("secret", "X") == absent["error"].replace("absent", "X")
    # Inside the folder, saving works.
    code, body = request(background, "POST", "/api/config/save", {"path": "tuned"})
    assert code == 200 and (workdir / "tuned.mocap").is_file()


def test_confine_path_names_what_is_wrong(tmp_path):
    (tmp_path / "a").mkdir()
    assert confine_path(tmp_path, "a/b.raw") == tmp_path.resolve() / "a" / "b.raw"
    assert confine_path(tmp_path, "cfg", suffix=".mocap").name == "cfg.mocap"
    for bad, message in [("", "give a file name"), (None, "give a file name"), ("/etc/passwd", "no absolute path"),
                         ("~root/x", "no absolute path"), ("a/../../x", "climbs out"), ("x\x00y", "NUL")]:
        with pytest.raises(ValueError, match=message):
            confine_path(tmp_path, bad)
    os.symlink("/", tmp_path / "root")
    with pytest.raises(ValueError, match="symlink"):
        confine_path(tmp_path, "root/etc/x")


def test_a_network_address_needs_allow_remote():
    check_bind_address("127.0.0.1", False)
    check_bind_address("::1", False)
    check_bind_address("localhost", False)
    check_bind_address("0.0.0.0", True)
    for host in ("0.0.0.0", "192.168.1.5", "::", "studio.lab"):
        with pytest.raises(ValueError, match="--allow-remote"):
            check_bind_address(host, False)


def test_the_cli_refuses_a_network_address_without_allow_remote(small_session):
    from click.testing import CliRunner

    from irmocap.cli import main

    result = CliRunner().invoke(main, ["ui", str(small_session), "--host", "0.0.0.0"], prog_name="irmocap")
    assert result.exit_code == 2
    assert "--allow-remote" in result.output


def test_the_cli_prints_the_token_url_which_is_the_only_way_in(small_session, tmp_path):
    process = subprocess.Popen([sys.executable, "-c", "from irmocap.cli import main; main()", "ui", str(small_session),
                                "--port", "0",
                                "--workdir", str(tmp_path)],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                               env={**os.environ, "COLUMNS": "300"})
    try:
        url = None
        lines = []
        deadline = time.monotonic() + 60
        while url is None and time.monotonic() < deadline:
            line = process.stdout.readline()
            if not line:
                break
            lines.append(line)
            if "?token=" in line:
                url = line.strip()
                lines.append(process.stdout.readline())  # where the files go
        assert url, "".join(lines)
        assert url.startswith("http://127.0.0.1:")
        with urllib.request.urlopen(url, timeout=30) as response:
            assert response.status == 200 and b"<script" in response.read()
        with pytest.raises(urllib.error.HTTPError) as refused:
            urllib.request.urlopen(url.split("?")[0] + "api/state", timeout=30)
        assert refused.value.code == 403
        assert any(str(tmp_path) in line for line in lines)  # where files go is said
    finally:
        process.terminate()
        process.wait(timeout=30)
