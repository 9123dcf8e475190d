"""Runs a StudioServer on its own thread and event loop (tests, benchmarks, notebooks).

    with BackgroundStudio(StudioServer(runner), port=0) as studio:
        print(studio.url)          # the page, with this launch's token (?token=...)
        studio.api("api/state")    # an API address; send studio.headers with it
"""

from __future__ import annotations

import asyncio
import threading

from .access import TOKEN_HEADER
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
    def address(self) -> str:
        """http://host:port/ (without the token)."""
        return f"http://{self.host}:{self.port}/"

    @property
    def url(self) -> str:
        """The page's address with the token, as `irmocap ui` prints it."""
        return f"{self.address}?token={self.server.token}"

    @property
    def headers(self) -> dict[str, str]:
        """What an API call sends besides its body: the token."""
        return {TOKEN_HEADER: self.server.token}

    def api(self, path: str) -> str:
        return self.address + path.lstrip("/")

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
