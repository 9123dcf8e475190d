"""What every subcommand shares: error messages instead of tracebacks, progress bars, tables."""

from __future__ import annotations

import functools
import os
from pathlib import Path
from typing import Callable, NoReturn

import click
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table

from .. import _core

console = Console(highlight=False)

#: Exit code of a command stopped with Ctrl-C: 128 + SIGINT, what shells report.
EXIT_INTERRUPTED = 130


def exit_interrupted(what_was_kept: str) -> NoReturn:
    """Ctrl-C: one line saying what was kept ("after 812 of 3000 frames: walk.bvh written with 812
    frames"), then exit code 130."""
    console.print(f"[yellow]interrupted {what_was_kept}", soft_wrap=True)
    raise SystemExit(EXIT_INTERRUPTED)


def frames_text(count: int) -> str:
    return f"{count} frame" if count == 1 else f"{count} frames"


# Said wherever a BVH is written: Blender's default import makes a 100x too tall actor at 24 frames/s.
BVH_IMPORT_HINT = "BVH is in cm: in Blender import with Scale 0.01 and 'Update Scene FPS'"


def friendly_errors(command: Callable) -> Callable:
    """Turns the engine's errors (bad files, bad values) into one clear line and exit code 1, and a
    Ctrl-C the command does not handle itself into one line and exit code 130 (not click's bare
    "Aborted!")."""

    @functools.wraps(command)
    def wrapper(*args, **kwargs):
        try:
            return command(*args, **kwargs)
        except (_core.FileError, ValueError, FileNotFoundError, FileExistsError, PermissionError) as error:
            raise click.ClickException(str(error)) from None
        except KeyboardInterrupt:
            # Every file irmocap writes is written whole (temporary file + rename) or not at all.
            exit_interrupted("before the end: no file was left half-written")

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
    """A (done, total) callback for the engine's long loops that advances `task`; its `.done` is
    the last count (for the line a Ctrl-C prints)."""
    started = {}

    def update(done: int, total: int) -> None:
        import time

        now = time.perf_counter()
        started.setdefault("t", now)
        elapsed = max(now - started["t"], 1e-9)
        update.done = done
        progress.update(task, completed=done, total=total, rate=f"{done / elapsed:6.0f} frames/s")

    update.done = 0
    return update


def refuse_overwrite(path: Path, overwrite: bool, option: str = "--out") -> None:
    if path.exists() and not overwrite:
        raise click.ClickException(f"{path} exists: choose another {option} or pass --overwrite")


def check_output_writable(path: Path, overwrite: bool, option: str = "--out") -> None:
    """Before any work starts: `path` can be written at the end, so a long replay does not end in
    "cannot create". Its folder exists and is writable, and it is not a folder, nor an existing
    file without --overwrite."""
    folder = path.parent
    if not folder.is_dir():
        raise click.ClickException(f"{option} {path}: the folder {folder} does not exist: create the folder first, "
                                   f"or choose another {option}")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise click.ClickException(f"{option} {path}: the folder {folder} is not writable; choose another {option}")
    if path.is_dir():
        raise click.ClickException(f"{option} {path} is a folder; give a file name")
    if path.exists() and not overwrite:
        raise click.ClickException(f"{path} exists: choose another {option} or pass --overwrite")


def table(title: str, columns: list[str]) -> Table:
    t = Table(title=title, title_justify="left", show_edge=False)
    for c in columns:
        t.add_column(c, justify="right" if c[:1].islower() else "left")
    return t


def parse_actor_options(ctx, param, values: tuple[str, ...]) -> tuple[tuple[str, Path, Path], ...]:
    """--actor NAME=models.toml,actor.mocap (repeated): (name, models, mocap) per actor, in order.
    A malformed one is a bad option (exit 2) with one sentence saying what is wrong."""
    actors = []
    for text in values:
        name, equals, files = text.partition("=")
        parts = files.split(",")
        if not equals or not name.strip() or len(parts) != 2 or not all(part.strip() for part in parts):
            raise click.BadParameter(f"'{text}' is not NAME=models.toml,actor.mocap (e.g. alice=alice/models.toml,"
                                     "alice/actor.mocap)", ctx=ctx, param=param)
        name = name.strip()
        if any(name == known for known, _, _ in actors):
            raise click.BadParameter(f"two actors are called '{name}'; give each --actor its own name", ctx=ctx,
                                     param=param)
        actors.append((name, Path(parts[0].strip()), Path(parts[1].strip())))
    return tuple(actors)


def session_options(command: Callable) -> Callable:
    """SESSION (a recorded session folder) and the actor files every replaying command takes."""
    command = click.option("--rig", "rig", type=click.Path(path_type=Path), default=None,
                           help="rig.toml to use instead of the session's own.")(command)
    command = click.option("--actor", "actors", multiple=True, metavar="NAME=MODELS,MOCAP",
                           callback=parse_actor_options,
                           help="One of several actors: NAME=models.toml,actor.mocap (repeat for each; instead of "
                                "--models and --mocap). Fits every actor's skeleton; a marker one actor took is "
                                "never another's.")(command)
    command = click.option("--mocap", type=click.Path(path_type=Path), default=None,
                           help="The actor's .mocap configuration (needs --models): fits the skeleton.")(command)
    command = click.option("--models", type=click.Path(path_type=Path), default=None,
                           help="models.toml with the rigid models (cap, vest, tools) to recognize; beside --actor, "
                                "the props (models that belong to no actor).")(command)
    return click.argument("session", type=click.Path(path_type=Path))(command)


def realtime_options(command: Callable) -> Callable:
    """--realtime-priority and --lock-memory: the time-critical threads (a node's capture and detect-and-publish
    loop; the solver's source and pipeline threads) under SCHED_FIFO, as capture hosts run them."""
    command = click.option("--lock-memory", is_flag=True,
                           help="Lock the process's memory in RAM (mlockall): no page fault on the hot path.")(command)
    return click.option("--realtime-priority", type=click.IntRange(1, 99), default=None, metavar="1-99",
                        help="Run the time-critical threads under SCHED_FIFO at this priority (10-40 suits; off by "
                             "default): a woken thread takes a core at once instead of waiting behind other work. "
                             "Needs CAP_SYS_NICE or an rtprio limit (limits.conf); refused, it warns and runs "
                             "normally. Cyclone DDS's own threads take theirs from CYCLONEDDS_URI "
                             "(Threads/Thread[@name=recv]/Scheduling, with Internal/MultipleReceiveThreads "
                             "false).")(command)


def check_session_folder(session: Path, what: str = "the folder that `irmocap record` wrote") -> None:
    """A SESSION argument is a recorded session's folder: say which of the usual mistakes it is (a
    path that does not exist, a file, a folder without session.toml) and what to give instead."""
    if not session.exists():
        raise click.ClickException(f"{session} does not exist: give a recorded session, {what}")
    if not session.is_dir():
        raise click.ClickException(f"{session} is a file, not a folder: give a recorded session, {what}")
    if not (session / "session.toml").is_file():
        raise click.ClickException(f"{session} is a folder without session.toml, not a recorded session: give {what}")


def open_session(session: Path, models: Path | None, mocap: Path | None, rig: Path | None,
                 actors: tuple[tuple[str, Path, Path], ...] = (), **options) -> _core.Session:
    """A replay Session with checks that name the missing file and what to do. SESSION may also be camera
    nodes on DDS ("dds:domain=N?cameras=cam0,cam1", `irmocap node`): live, with the rig from --rig.
    `actors` (--actor): several actors, (name, models, mocap) each, instead of models + mocap; `models`
    beside them are the props (models that belong to no actor, tracked beside the actors)."""
    if str(session).startswith("dds:"):
        if rig is None:
            raise click.UsageError("a dds: source (camera nodes) needs --rig rig.toml with the cameras' calibration")
        options.pop("paced", None)  # live cameras come at their own pace
        options.pop("speed", None)
    else:
        check_session_folder(session)
    for path, what in ((models, "--models"), (mocap, "--mocap"), (rig, "--rig")):
        if path is not None and not path.is_file():
            raise click.ClickException(f"{what} {path} does not exist")
    if actors and mocap is not None:
        raise click.UsageError("give either --actor (each actor's models and .mocap) or --models/--mocap, not both "
                               "(--models beside --actor names the props)")
    if mocap is not None and models is None:
        raise click.UsageError("--mocap needs --models (the actor's rigid models)")
    for name, actor_models, actor_mocap in actors:
        for path, what in ((actor_models, "models"), (actor_mocap, ".mocap")):
            if not path.is_file():
                raise click.ClickException(f"--actor {name}: its {what} {path} does not exist")
    source = str(session) if str(session).startswith("dds:") else f"replay:{session}"
    if actors:
        opened = _core.Session(source=source, actors=[(name, m, c) for name, m, c in actors], models=models,
                               rig=str(rig or ""), **options)
        for warning in opened.model_warnings:  # models recognition could confuse: the user should know
            click.echo(f"warning: {warning}", err=True)
        return opened
    return _core.Session(source=source, models=models, mocap=mocap, rig=str(rig or ""), **options)


def rate_text(done: int, started_s: float) -> str:
    import time

    return f"{done / max(time.perf_counter() - started_s, 1e-9):6.0f} frames/s"
