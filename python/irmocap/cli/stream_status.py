"""The live status line of ``irmocap serve``: per output the clients connected (where the protocol
knows them), frames/s sent and frames dropped. On a terminal a rich line on stderr refreshed about
twice a second; otherwise (a log, a pipe) a plain line every few seconds, and one at the end."""

from __future__ import annotations

import threading
import time

from rich.console import Console
from rich.live import Live
from rich.text import Text

REFRESH_PER_SECOND = 2.0
PLAIN_EVERY_S = 3.0
RATE_WINDOW_S = 0.4  # frames/s is measured over at least this long, however often the line is drawn


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


class _Rate:
    """Frames per second from a growing count, over windows of at least RATE_WINDOW_S."""

    def __init__(self) -> None:
        self.t, self.count, self.per_s = time.perf_counter(), 0, 0.0

    def update(self, count: int) -> float:
        now = time.perf_counter()
        if now - self.t >= RATE_WINDOW_S:
            self.per_s = (count - self.count) / (now - self.t)
            self.t, self.count = now, count
        return self.per_s


class StreamStatus:
    """``status.start()``, ``status.frames = n`` per frame handed to the outputs (LSL's count: it
    is pushed in the loop), ``status.stop()``; the servers' lines come from their own counters."""

    def __init__(self, servers, lsl_outlet=None, console: Console | None = None) -> None:
        self.servers, self.lsl_outlet = list(servers), lsl_outlet
        self.console = console or Console(stderr=True, highlight=False)
        self.frames = 0
        self._rates = {id(s): _Rate() for s in self.servers}
        self._lsl_rate = _Rate()
        self._started = time.perf_counter()
        self._live: Live | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def parts(self) -> list[tuple[str, str, str, str]]:
        """(output, clients, frames/s, dropped) per output, as words."""
        out = []
        for server in self.servers:
            stats = server.stats
            clients = stats.get("clients")
            if clients is None:  # the protocol does not know its receivers
                who = "multicast" if server.name == "natnet" else "send-only"
            else:
                who = _plural(clients, "client")
            rate = self._rates[id(server)].update(stats["sent"])
            out.append((server.name, who, f"{rate:.0f} frames/s", f"{stats['dropped']} dropped"))
        if self.lsl_outlet is not None:
            # LSL knows whether anyone listens, not how many (to any actor's skeleton stream).
            skeletons = getattr(self.lsl_outlet, "skeletons", [self.lsl_outlet.skeleton])
            who = "inlet connected" if any(o.have_consumers() for o in skeletons) else "no inlet"
            rate = self._lsl_rate.update(self.frames)
            out.append(("lsl", who, f"{rate:.0f} frames/s", "0 dropped"))
        return out

    def head(self) -> str:
        return f"{time.perf_counter() - self._started:.0f} s, {self.frames} frames"

    def plain(self) -> str:
        return f"streaming {self.head()}: " + " | ".join(f"{name} {who}, {rate}, {dropped}"
                                                           for name, who, rate, dropped in self.parts())

    def __rich__(self) -> Text:
        line = Text()
        line.append(f"streaming {self.head()}  ", style="bold")
        for i, (name, who, rate, dropped) in enumerate(self.parts()):
            if i:
                line.append("  ·  ", style="dim")
            line.append(name, style="bold cyan")
            line.append(f" {who}, {rate}, ")
            line.append(dropped, style="red" if not dropped.startswith("0 ") else "")
        return line

    def start(self) -> None:
        """Starts drawing (once: again does nothing)."""
        if self._live is not None or self._thread is not None:
            return
        if self.console.is_terminal:
            self._live = Live(self, console=self.console, refresh_per_second=REFRESH_PER_SECOND, transient=False)
            self._live.start()
        else:
            self._thread = threading.Thread(target=self._print_plain, name="serve status", daemon=True)
            self._thread.start()

    def _print_plain(self) -> None:
        while not self._stop.wait(PLAIN_EVERY_S):
            self.console.print(self.plain(), soft_wrap=True)

    def stop(self) -> None:
        """Ends the line (the last state stays on screen; in a log, one last line); idempotent."""
        if self._live is not None:
            self._live.stop()
            self._live = None
        elif self._thread is not None:
            self._stop.set()
            self._thread.join()
            self._thread = None
            self.console.print(self.plain(), soft_wrap=True)
