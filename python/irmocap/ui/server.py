"""The studio's web server (aiohttp): static page, JSON actions, and a WebSocket of sampled frames.

Frames: one sampler task takes the newest frame the session delivered, at most `max_hz` times a
second (a page may ask for fewer: /?hz=10) and only while a browser is connected, builds its view once (images encoded only for
these sampled frames) and hands it to every client. Each client has a one-slot mailbox and its
own sender: a client slower than the sampler gets the newest view when it is ready again and
misses the ones in between. Nothing here waits on the pipeline or makes it wait.

Access (access.py): a per-launch token on the page, every API call and /ws; Host and Origin
must be the studio's own; POST bodies only as application/json; every path a request names stays
inside the studio's folder (`workdir`: the replayed session's folder unless given), a RAW export's
inside the exports folder (exports.py: the replayed session's exports/ unless given), under a
new numbered name where the file exists.

Actions (POST /api/..., JSON in and out; errors are {"error": "..."} with status 400):
transport (start, stop, play, pause, step, seek, speed), config (change, reset, load, save; each
names its actor with "actor", the first when absent),
export (RAW capture of N records into the exports folder), record (start into a folder, stop),
calibration (the wizard: start collecting a wand wave, stop, clear, calibrate, collect an L-frame and
set the floor, save the rig and optionally run the session on it: every page then gets a new
hello), and GET /api/state,
/api/config/listing, /api/calibration, /api/calibration/coverage.png.
"""

from __future__ import annotations

import asyncio
import json
import logging
import os
import time
from pathlib import Path

from aiohttp import WSMsgType, web

from .. import _core
from .access import AccessPolicy, confine_path, new_token
from .calibration_wizard import CalibrationWizard
from .config_fields import apply_changes, config_to_dict
from .exports import exports_folder, free_path
from .frame_view import IMAGE_FORMATS, actors_description, build_frame_view, rig_description
from .runner import SessionRunner

log = logging.getLogger("irmocap.ui")

STATIC_DIR = Path(__file__).parent / "static"
# Debian's libjs-three (three.js r111); IRMOCAP_THREE_DIR points elsewhere. No CDN: served locally.
THREE_DIR = Path(os.environ.get("IRMOCAP_THREE_DIR", "/usr/share/javascript/three"))
STATUS_INTERVAL_S = 0.25


class _Client:
    def __init__(self, ws: web.WebSocketResponse, max_hz: float) -> None:
        self.ws = ws
        self.min_interval_s = 1.0 / max_hz  # this client's own rate (?hz=N), at most the server's
        self.last_frame_s = 0.0
        self.mailbox: str | None = None  # newest undelivered frame view (older ones are replaced)
        self.status: str | None = None
        self.hello: str | None = None  # a new hello (the session's rig changed): sent first
        self.wake = asyncio.Event()
        self.sent_frames = 0
        self.replaced_frames = 0


class StudioServer:
    """Serves one SessionRunner to any number of browsers."""

    def __init__(self, runner: SessionRunner, max_hz: float = 30.0, max_image_width: int = 320,
                 workdir: Path | None = None, image_format: str = "jpg", token: str | None = None,
                 allow_remote: bool = False, exports_dir: Path | None = None) -> None:
        if not 0 < max_hz <= 240:
            raise ValueError(f"max_hz must be in (0, 240], got {max_hz}")
        if image_format not in IMAGE_FORMATS:
            raise ValueError(f"image format {image_format!r}: use one of {', '.join(IMAGE_FORMATS)}")
        self.image_format = image_format
        self.runner = runner
        self.max_hz = max_hz
        self.max_image_width = max_image_width
        # Where requests may read and write: the replayed session's folder, else the current one.
        self.workdir = Path(workdir or runner.folder or Path.cwd()).resolve()
        if not self.workdir.is_dir():
            raise ValueError(f"the studio's folder {self.workdir} is not a folder: give an existing --workdir")
        # Where the RAW exports go: --exports, else the replayed session's exports/, else the workdir's.
        self.exports_dir = exports_folder(exports_dir, runner.folder, self.workdir)
        self.token = token or new_token()
        self.allow_remote = allow_remote
        self.access: AccessPolicy | None = None  # set by serve(), which knows the address
        self.clients: set[_Client] = set()
        self.wizard = CalibrationWizard(runner)
        self.frames_built = 0
        self._last_seq = -1
        self._tasks: list[asyncio.Task] = []
        self.app = self._make_app()

    # --- app --------------------------------------------------------------------------------------
    def _make_app(self) -> web.Application:
        app = web.Application(client_max_size=4 * 1024 * 1024, middlewares=[self._access_middleware])
        app.router.add_get("/", self._index)
        app.router.add_get("/ws", self._websocket)
        app.router.add_get("/api/state", self._state)
        app.router.add_get("/api/config/listing", self._listing)
        app.router.add_post("/api/transport", self._transport)
        app.router.add_post("/api/config", self._config_change)
        app.router.add_post("/api/config/reset", self._config_reset)
        app.router.add_post("/api/config/load", self._config_load)
        app.router.add_post("/api/config/save", self._config_save)
        app.router.add_post("/api/export", self._export)
        app.router.add_post("/api/record", self._record)
        app.router.add_get("/api/calibration", self._calibration_state)
        app.router.add_get("/api/calibration/coverage.png", self._calibration_coverage)
        app.router.add_post("/api/calibration", self._calibration)
        app.router.add_static("/static/", STATIC_DIR)
        if THREE_DIR.is_dir():
            app.router.add_static("/vendor/three/", THREE_DIR)
        else:
            log.warning("three.js not found in %s (apt-get install libjs-three): the 3D view stays empty", THREE_DIR)
        app.on_startup.append(self._on_startup)
        app.on_shutdown.append(self._on_shutdown)
        return app

    @web.middleware
    async def _access_middleware(self, request: web.Request, handler):
        if self.access is None:
            return web.Response(status=503, text="the studio is not serving yet")
        return await self.access.middleware(request, handler)

    async def _on_startup(self, app: web.Application) -> None:
        self._tasks.append(asyncio.create_task(self._sample_loop()))
        self._tasks.append(asyncio.create_task(self._status_loop()))

    async def _on_shutdown(self, app: web.Application) -> None:
        for task in self._tasks:
            task.cancel()
        for client in list(self.clients):
            await client.ws.close()

    # --- sampling ---------------------------------------------------------------------------------
    async def _sample_loop(self) -> None:
        loop = asyncio.get_running_loop()
        period = 1.0 / self.max_hz
        while True:
            started = time.monotonic()
            if self.clients:
                seq, fc = self.runner.latest()
                if fc is not None and seq != self._last_seq:
                    self._last_seq = seq
                    try:
                        view = await loop.run_in_executor(None, self._build_view, fc)
                    except Exception as error:  # a bad frame must not end the stream
                        log.exception("building the frame view failed")
                        view = json.dumps({"type": "error", "message": f"frame view failed: {error}"})
                    del fc
                    self._publish(view, status=False)
            await asyncio.sleep(max(0.0, period - (time.monotonic() - started)))

    def _build_view(self, fc: _core.FrameContext) -> str:
        view = build_frame_view(fc, self.runner.rig, self.max_image_width, image_format=self.image_format,
                                newest_images=self.runner.newest_images())
        view["seq"] = self.frames_built
        self.frames_built += 1
        return json.dumps(view, separators=(",", ":"))

    async def _status_loop(self) -> None:
        while True:
            if self.clients:
                self._publish(json.dumps(self._status_message()), status=True)
            await asyncio.sleep(STATUS_INTERVAL_S)

    def _status_message(self) -> dict:
        status = self.runner.status()
        status["type"] = "status"
        status["clients"] = len(self.clients)
        status["frames_built"] = self.frames_built
        # The running configuration, so that every page shows changes made elsewhere (another
        # browser, a script): small, and only shown by the page when it differs.
        status.update(self._config_state())
        # The wizard's live state while it collects (coverage: nine counts per camera; the mask).
        wizard = self.wizard
        busy = wizard.collector is not None or wizard.floor_collector is not None or wizard.mask_collector is not None
        status["calibration"] = wizard.status() if busy else None
        return status

    def _publish(self, message: str, status: bool) -> None:
        now = time.monotonic()
        for client in self.clients:
            if status:
                client.status = message
            else:
                if now - client.last_frame_s < 0.9 * client.min_interval_s:
                    continue  # a client that asked for fewer frames a second
                client.last_frame_s = now
                if client.mailbox is not None:
                    client.replaced_frames += 1
                client.mailbox = message
            client.wake.set()

    def _announce_hello(self) -> None:
        hello = json.dumps(self._hello())
        for client in self.clients:
            client.hello = hello
            client.mailbox = None  # drawn on the old rig
            client.wake.set()

    async def _sender(self, client: _Client) -> None:
        while not client.ws.closed:
            await client.wake.wait()
            client.wake.clear()
            for slot in ("hello", "status", "mailbox"):
                message = getattr(client, slot)
                setattr(client, slot, None)
                if message is not None and not client.ws.closed:
                    await client.ws.send_str(message)  # a slow client waits here; the sampler does not
                    client.sent_frames += slot == "mailbox"

    # --- handlers ---------------------------------------------------------------------------------
    async def _index(self, request: web.Request) -> web.FileResponse:
        return web.FileResponse(STATIC_DIR / "index.html")

    async def _websocket(self, request: web.Request) -> web.WebSocketResponse:
        ws = web.WebSocketResponse(heartbeat=20.0, max_msg_size=1 << 20)
        await ws.prepare(request)
        try:
            hz = min(self.max_hz, float(request.query.get("hz", self.max_hz)))
        except ValueError:
            hz = self.max_hz
        client = _Client(ws, max(0.5, hz))
        await ws.send_str(json.dumps(self._hello()))
        self.clients.add(client)
        sender = asyncio.create_task(self._sender(client))
        try:
            async for message in ws:  # the page sends nothing but pings; actions go through POST
                if message.type == WSMsgType.ERROR:
                    break
        finally:
            self.clients.discard(client)
            sender.cancel()
        return ws

    def _hello(self) -> dict:
        runner = self.runner
        capture = runner.raw_capture
        return {
            "type": "hello",
            "source": runner.source,
            "seekable": runner.frame_count is not None,  # replay and simulator; live cameras cannot
            "frame_count": runner.frame_count,
            "cameras": rig_description(runner.rig),
            "joint_names": list(_core.JOINT_NAMES),
            "joint_parents": list(_core.JOINT_PARENTS),
            "has_actor": runner.has_actor,
            # Every actor (name, colour): the 3D view draws each, the MoCap panel tunes each.
            "actors": actors_description(runner.actor_names),
            **self._config_state(),
            "defaults": config_to_dict(runner.default_config),
            "config_path": str(runner.loaded_config_path) if runner.loaded_config_path else "",
            "config_paths": {name: str(path) if path else "" for name, path in runner.config_paths.items()},
            "export_capacity": capture.capacity if capture else 0,
            "exports_dir": str(self.exports_dir),
            "recorder": True,  # the session bar's Rec: irmocap.Recording (lossless session folder)
            "max_hz": self.max_hz,
            "status": self._status_message(),
        }

    async def _state(self, request: web.Request) -> web.Response:
        return web.json_response(self._hello())

    async def _listing(self, request: web.Request) -> web.Response:
        try:
            config = self.runner.config_of(request.query.get("actor"))
        except ValueError as error:
            return _error(str(error))
        return web.Response(text=config.listing(), content_type="text/plain")

    async def _transport(self, request: web.Request) -> web.Response:
        body = await _json(request)
        action = body.get("action")
        runner = self.runner
        try:
            if action == "start":
                await _blocking(runner.start)
            elif action == "stop":
                await _blocking(runner.stop)
            elif action == "play":
                await _blocking(runner.play)
            elif action == "pause":
                runner.pause()
            elif action == "step":
                await _blocking(runner.step, int(body.get("frames", 1)))
            elif action == "seek":
                if not isinstance(body.get("frame"), int):
                    return _error("seek needs an integer 'frame'")
                await _blocking(runner.seek, body["frame"])
            elif action == "speed":
                await _blocking(runner.set_speed, float(body.get("speed", 1.0)), bool(body.get("paced", True)))
            else:
                return _error(f"unknown transport action {action!r}: use start, stop, play, pause, step, seek, speed")
        except (ValueError, TypeError) as error:
            return _error(str(error))
        return web.json_response(self._status_message())

    def _config_state(self) -> dict:
        """The running configurations and their version: a status built before a change can arrive
        after the change's answer; the page keeps the newer one. "config" is the first actor's,
        "configs" every actor's by name."""
        version, configs = self.runner.configs_state()
        shown = {name: config_to_dict(config) for name, config in configs.items()}
        first = next(iter(shown.values()), None)
        return {"config": first, "configs": shown, "config_version": version}

    def _need_actor(self, body: dict | None = None) -> str:
        """The actor a request names ("actor"; the first when absent), checked."""
        actor = (body or {}).get("actor")
        if actor is not None and not isinstance(actor, str):
            raise ValueError("'actor' must be an actor's name (a string)")
        return self.runner.actor_name(actor)

    async def _config_change(self, request: web.Request) -> web.Response:
        body = await _json(request)
        try:
            actor = self._need_actor(body)
            config = apply_changes(self.runner.config_of(actor), body.get("changes", {}))
            await _blocking(self.runner.apply_config, config, actor)  # several actors: the session reopens
        except ValueError as error:
            return _error(str(error))
        return web.json_response({**self._config_state(), "actor": actor})

    async def _config_reset(self, request: web.Request) -> web.Response:
        body = await _json(request)
        try:
            actor = self._need_actor(body)
            await _blocking(self.runner.apply_config, _core.MocapConfig(), actor)
        except ValueError as error:
            return _error(str(error))
        return web.json_response({**self._config_state(), "actor": actor})

    def _path(self, body: dict, key: str = "path", suffix: str | None = None) -> Path:
        return confine_path(self.workdir, body.get(key), key, suffix)

    async def _config_load(self, request: web.Request) -> web.Response:
        body = await _json(request)
        try:
            actor = self._need_actor(body)
            path = self._path(body)
            if not path.is_file():
                what = "is not a file" if path.exists() else "does not exist"
                raise ValueError(f"{path.relative_to(self.workdir)} {what} in {self.workdir}: give a .mocap file")
            config = _core.MocapConfig.load(path)
            await _blocking(self.runner.apply_config, config, actor)
            self.runner.config_paths[actor] = path
            if actor == self.runner.actor_names[0]:
                self.runner.loaded_config_path = path
        except (ValueError, _core.FileError) as error:
            return _error(str(error))
        return web.json_response({**self._config_state(), "path": str(path), "actor": actor})

    async def _config_save(self, request: web.Request) -> web.Response:
        body = await _json(request)
        try:
            actor = self._need_actor(body)
            path = self._path(body, suffix=".mocap")
            if path.exists() and not body.get("overwrite", False):
                return web.json_response({"exists": True, "path": str(path)}, status=409)
            self.runner.config_of(actor).save(path)
        except (ValueError, _core.FileError, OSError) as error:
            return _error(str(error))
        return web.json_response({"path": str(path), "actor": actor})

    async def _record(self, request: web.Request) -> web.Response:
        body = await _json(request)
        try:
            return web.json_response(await _record_action(self, body))
        except (ValueError, _core.FileError, OSError, RuntimeError) as error:
            return _error(str(error))

    async def _calibration_state(self, request: web.Request) -> web.Response:
        return web.json_response(self.wizard.status())

    async def _calibration_coverage(self, request: web.Request) -> web.Response:
        try:
            return web.Response(body=self.wizard.coverage_png(), content_type="image/png")
        except ValueError as error:
            return _error(str(error), status=404)

    async def _calibration(self, request: web.Request) -> web.Response:
        body = await _json(request)
        action = body.get("action")
        wizard = self.wizard
        try:
            if action == "start":
                wand_mm = body.get("wand_mm")
                if isinstance(wand_mm, bool) or not isinstance(wand_mm, (int, float)):
                    raise ValueError("give the wand length in mm ('wand_mm'; 0 for a single marker)")
                return web.json_response(wizard.start(float(wand_mm)))
            if action == "stop":
                return web.json_response(wizard.stop())
            if action == "mask_start":
                return web.json_response(wizard.mask_start())
            if action == "mask_clear":
                return web.json_response(wizard.mask_clear())
            if action == "clear":
                return web.json_response(wizard.clear())
            if action == "calibrate":
                return web.json_response(await _blocking(wizard.calibrate))
            if action == "floor_start":
                legs = [body.get(k, d) for k, d in (("x_leg_mm", 500.0), ("y_leg_mm", 300.0), ("marker_height_mm", 0.0))]
                if any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in legs):
                    raise ValueError("the L-frame needs numbers: x_leg_mm, y_leg_mm, marker_height_mm")
                return web.json_response(wizard.floor_start(*map(float, legs)))
            if action == "floor_set":
                return web.json_response(await _blocking(wizard.floor_set))
            if action == "save":
                path = self._path(body, suffix=".toml")
                use = bool(body.get("use", False))
                try:
                    state = await _blocking(wizard.save, path, bool(body.get("overwrite", False)), use)
                except FileExistsError as exists:  # the page asks, then saves again with overwrite
                    return web.json_response({"exists": True, "path": str(exists)}, status=409)
                if use:
                    self._announce_hello()  # every page redraws the cameras of the new rig
                return web.json_response(state)
            raise ValueError(f"unknown calibration action {action!r}: use start, stop, clear, calibrate, floor_start, "
                             "floor_set, mask_start, mask_clear or save")
        except (ValueError, _core.FileError, OSError, RuntimeError) as error:
            return _error(str(error))

    async def _export(self, request: web.Request) -> web.Response:
        """A RAW export of `count` records into the exports folder: a name that exists already is
        never overwritten (the next free <name>-2.raw, -3, ... is used, and answered)."""
        body = await _json(request)
        capture = self.runner.raw_capture
        try:
            self._need_actor()
            if capture is None:
                raise ValueError("the RAW export holds one actor's skeleton: with several actors use "
                                 "`irmocap export SESSION --actor ...` (one BVH per actor)")
            asked = confine_path(self.exports_dir, body.get("path"), "path", suffix=".raw",
                                 folder="the exports folder", option="--exports")
            count = body.get("count")
            if isinstance(count, bool) or not isinstance(count, int) or count < 1:
                raise ValueError("give the number of records to export (a whole number >= 1)")
            if count > capture.capacity:
                raise ValueError(f"{count} records do not fit the memory budget: at most {capture.capacity}")
            try:
                asked.parent.mkdir(parents=True, exist_ok=True)
            except OSError as error:
                raise ValueError(f"cannot create the exports folder {asked.parent} ({error.strerror or error}): "
                                 "start irmocap ui with --exports DIR, a folder you can write into") from None
            path = free_path(asked)
            capture.start(path, count, overwrite=False)
        except (ValueError, _core.FileError, OSError, RuntimeError) as error:
            return _error(str(error))
        return web.json_response({"path": str(path), "asked": str(asked), "renamed": path != asked, "count": count,
                                  "capacity": capture.capacity, "folder": str(self.exports_dir)})


async def _record_action(server: "StudioServer", body: dict) -> dict:
    runner = server.runner
    if body.get("action") == "stop":
        return {"recording": await _blocking(runner.stop_recording)}
    if body.get("action") != "start":
        raise ValueError("record needs action 'start' (with 'path') or 'stop'")
    frames = body.get("frames")
    if frames is not None and (isinstance(frames, bool) or not isinstance(frames, int) or frames < 1):
        raise ValueError("frames must be a whole number >= 1 (or absent: until stopped)")
    storage = body.get("storage", "png")
    if storage not in ("png", "ffv1"):
        raise ValueError(f"storage {storage!r}: use png or ffv1")
    path = server._path(body)
    await _blocking(runner.start_recording, path, frames, storage, bool(body.get("overwrite", False)))
    return {"recording": runner.recording.status}


async def _json(request: web.Request) -> dict:
    """The body as a dict ({} if none); the access middleware has refused any other content type."""
    try:
        body = await request.json()
    except (json.JSONDecodeError, UnicodeDecodeError):
        return {}
    return body if isinstance(body, dict) else {}


async def _blocking(fn, *args):
    """Session calls that join threads (stop, seek) run off the event loop."""
    return await asyncio.get_running_loop().run_in_executor(None, fn, *args)


def _error(message: str, status: int = 400) -> web.Response:
    return web.json_response({"error": message}, status=status)


async def serve(server: StudioServer, host: str, port: int) -> web.AppRunner:
    """Starts serving (returns once listening); stop with `await app_runner.cleanup()`. A
    non-loopback `host` needs the server's allow_remote (ValueError otherwise)."""
    server.access = AccessPolicy(server.token, host, server.allow_remote)
    app_runner = web.AppRunner(server.app, access_log=None)
    await app_runner.setup()
    site = web.TCPSite(app_runner, host, port)
    await site.start()
    return app_runner
