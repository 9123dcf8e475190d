"""Runs a StudioServer on its own thread and event loop (tests, benchmarks, notebooks).

    with BackgroundStudio(StudioServer(runner), port=0) as studio:
        print(studio.url)
"""

from __future__ import annotations

import asyncio
import threading

from .server import StudioServer, serve


class BackgroundStudio:
    def __init__(self, server: StudioServer, host: str = "127.0.0.1", port: int = 0) -> None:
        self.server = server
        self.host = host
        self._requested_port = port
        self.port: int | None = None
        self._loop = asyncio.new_event_loop()
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._app_runner = None
        self._thread = threading.Thread(target=self._run, name="irmocap-ui-server", daemon=True)

    @property
    def url(self) -> str:
        return f"http://{self.host}:{self.port}/"

    def start(self) -> "BackgroundStudio":
        self._thread.start()
        if not self._ready.wait(timeout=30):
            raise RuntimeError("the UI server did not start within 30 s")
        if self._error:
            raise self._error
        return self

    def _run(self) -> None:
        asyncio.set_event_loop(self._loop)
        try:
            self._app_runner = self._loop.run_until_complete(serve(self.server, self.host, self._requested_port))
            sockets = self._app_runner.addresses
            self.port = sockets[0][1]
        except BaseException as error:  # handed to start()
            self._error = error
            self._ready.set()
            return
        self._ready.set()
        self._loop.run_forever()
        self._loop.run_until_complete(self._app_runner.cleanup())
        self._loop.close()

    def close(self) -> None:
        if self._thread.is_alive():
            self._loop.call_soon_threadsafe(self._loop.stop)
            self._thread.join(timeout=10)

    def __enter__(self) -> "BackgroundStudio":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()
