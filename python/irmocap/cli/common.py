"""What every subcommand shares: error messages instead of tracebacks, progress bars, tables."""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Callable

import click
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table

from .. import _core

console = Console(highlight=False)


def friendly_errors(command: Callable) -> Callable:
    """Turns the engine's errors (bad files, bad values) into one clear line and exit code 1."""

    @functools.wraps(command)
    def wrapper(*args, **kwargs):
        try:
            return command(*args, **kwargs)
        except (_core.FileError, ValueError, FileNotFoundError, FileExistsError, PermissionError) as error:
            raise click.ClickException(str(error)) from None

    return wrapper


def frames_progress(description: str) -> Progress:
    """A progress bar with count, rate and time left (to stderr, so stdout stays clean)."""
    return Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[rate]}"),
        TimeRemainingColumn(),
        console=Console(stderr=True),
        transient=False,
    )


def progress_callback(progress: Progress, task) -> Callable[[int, int], None]:
    """A (done, total) callback for the engine's long loops that advances `task`."""
    started = {}

    def update(done: int, total: int) -> None:
        import time

        now = time.perf_counter()
        started.setdefault("t", now)
        elapsed = max(now - started["t"], 1e-9)
        progress.update(task, completed=done, total=total, rate=f"{done / elapsed:6.0f} frames/s")

    return update


def refuse_overwrite(path: Path, overwrite: bool) -> None:
    if path.exists() and not overwrite:
        raise click.ClickException(f"{path} exists: choose another --out or pass --overwrite")


def table(title: str, columns: list[str]) -> Table:
    t = Table(title=title, title_justify="left", show_edge=False)
    for c in columns:
        t.add_column(c, justify="right" if c[:1].islower() else "left")
    return t
