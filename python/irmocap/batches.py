"""Whole archives at once: ``irmocap replay|label|export`` over many takes on Dask distributed,
one task per take (issue 18). From Python::

    results = irmocap.batch("label", ["s01.c3d", "s02.c3d"], "labelled/", models="models.toml",
                            mocap="actor.mocap", formats=[".bvh"])
    failed = [r for r in results if not r.ok]

Each task runs the very command a single ``irmocap label TRIAL --out labelled/s01.bvh ...`` runs
(the click command, in the worker process), so a take's files are those of running it alone. A
take's outputs are named after it in the out folder (``s01.bvh``; a session folder ``walk/`` gives
``walk.c3d``), beside ``s01.label.txt``, the report the command printed (for ``replay`` that report
is the result). A take that fails is reported with its error and writes nothing; the others go on.

Dask: a local cluster sized to the machine by default (one single-threaded worker process per core,
at most one per take), or a running scheduler (``scheduler="tcp://host:8786"``) whose workers have
irmocap installed and see the takes and the out folder at the same paths (a shared file system).
Needs the optional ``distributed`` package (``pip install 'irmocap[batch]'``).
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Sequence

#: The commands a batch runs, and the output formats each writes per take.
BATCH_COMMANDS = ("replay", "label", "export")
LABEL_FORMATS = (".c3d", ".trc", ".csm", ".bvh", ".raw")
EXPORT_FORMATS = (".c3d", ".trc", ".csm", ".bvh", ".raw")
INSTALL_HINT = "pip install 'irmocap[batch]' (or: pip install distributed)"

#: Exit codes a take ends with besides 0 (the single commands' own).
EXIT_BELOW_MIN_COMPLETE = 3


@dataclass
class TakeResult:
    """What one take of a batch gave: ``exit_code`` is the single command's (0 ok, 1 an error,
    2 a bad option, 3 below --min-complete with the outputs kept), ``error`` its one-line message
    (None when it ran to the end), ``outputs`` the files it wrote, ``report`` what it printed."""

    take: Path
    name: str
    exit_code: int
    error: str | None
    outputs: list[Path] = field(default_factory=list)
    report: str = ""
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return self.exit_code == 0

    @property
    def skeleton_complete(self) -> str | None:
        """"98.5 %": the report's share of frames with the whole skeleton, if it has one."""
        match = re.search(r"skeleton complete \(all \d+ joints[^)]*\)\s*│\s*([\d.]+ %)", self.report)
        return match.group(1) if match else None


@dataclass
class TakePlan:
    """One task: the take, the name its outputs get, and the single command's arguments."""

    take: Path
    name: str
    arguments: list[str]
    outputs: list[Path]
    report: Path


def take_name(take: Path) -> str:
    """The name a take's outputs get: a trial file's stem (walk.c3d -> walk), a session folder's name."""
    return take.stem if take.suffix.lower() in (".c3d", ".trc") else take.name


def plan_batch(command: str, takes: Iterable[str | Path], out: str | Path, *, models: str | Path | None = None,
               mocap: str | Path | None = None, rig: str | Path | None = None, formats: Sequence[str] = (),
               overwrite: bool = False, min_complete_pct: float | None = None,
               actors: Sequence[tuple[str, str | Path, str | Path]] = ()) -> list[TakePlan]:
    """Every take's task, with absolute paths (a worker's folder is not ours). `actors` (replay,
    export, label): several actors, (name, models, mocap) each, instead of models + mocap (`models`
    beside them: the props); export and label then write a BVH or RAW per actor (TAKE_NAME.bvh) and a
    C3D, TRC or CSM with every actor's joints. Raises ValueError for
    arguments that cannot work (no takes, two takes of one name, a format the command does not
    write) and FileExistsError when outputs exist without `overwrite`, before any work starts."""
    if command not in BATCH_COMMANDS:
        raise ValueError(f"unknown batch command {command!r}: use one of {', '.join(BATCH_COMMANDS)}")
    takes = [Path(t).absolute() for t in takes]
    if not takes:
        raise ValueError("no takes given: name the trials (label) or session folders (replay, export) to run")
    formats = [f if f.startswith(".") else f".{f}" for f in (x.lower() for x in formats)]
    allowed = {"label": LABEL_FORMATS, "export": EXPORT_FORMATS, "replay": ()}[command]
    for f in formats:
        if f not in allowed:
            raise ValueError(f"{command} writes no '{f}' files; use " + (", ".join(allowed) if allowed else
                             "no --format (replay writes its report)"))
    if command == "label" and not actors and (models is None or mocap is None):
        raise ValueError("label needs --models and --mocap (the actor's), or --actor for each of several")
    if command == "label" and len(formats) != 1:
        raise ValueError("label writes one format per take: give one --format")
    if command == "export" and not formats:
        raise ValueError("export needs at least one --format (c3d, trc, csm, bvh, raw)")
    # What every take would be refused for alike is said once, before any work.
    if actors and mocap is not None:
        raise ValueError("give either --actor (each actor's models and .mocap) or --models/--mocap, not both "
                         "(--models beside --actor names the props)")
    if actors and command == "label" and models is not None:
        raise ValueError("give either --actor (each actor's models and .mocap) or --models and --mocap, not both "
                         "(label reads a trial's props from its labels)")
    props = models if actors else None  # models beside actors: the props
    if actors:  # the checks below ask for an actor: the first stands for them
        models, mocap = actors[0][1], actors[0][2]
    if mocap is not None and models is None:
        raise ValueError("--mocap needs --models (the actor's rigid models)")
    if min_complete_pct is not None and mocap is None:
        raise ValueError("--min-complete gates the skeleton: give --models and --mocap")
    if command == "export" and mocap is None and any(f != ".c3d" for f in formats):
        raise ValueError("the formats other than C3D hold the skeleton: give --models and --mocap")
    if command == "export" and models is None:
        raise ValueError("export needs --models (C3D's labelled markers and the skeleton come from the models)")
    out = Path(out).absolute()
    by_name: dict[str, Path] = {}
    for take in takes:
        other = by_name.setdefault(take_name(take), take)
        if other != take:
            raise ValueError(f"two takes would write outputs of one name, {take_name(take)}: {other} and {take}; "
                             "give takes with different names (or run them in two batches with two --out folders)")
    shared: list[str] = []
    for name, actor_models, actor_mocap in actors:
        shared += ["--actor", f"{name}={Path(actor_models).absolute()},{Path(actor_mocap).absolute()}"]
    for option, path in (("--models", props if actors else models), ("--mocap", None if actors else mocap),
                         ("--rig", rig)):
        if path is not None:
            shared += [option, str(Path(path).absolute())]
    if min_complete_pct is not None:
        shared += ["--min-complete", repr(float(min_complete_pct))]
    if overwrite:
        shared.append("--overwrite")
    plans = []
    for take in takes:
        name = take_name(take)
        outputs = [out / f"{name}{f}" for f in formats]
        arguments = [command, str(take), *shared]
        for path in outputs:
            arguments += ["--out", str(path)]
        if actors:  # X_NAME.bvh (.raw) per actor for --out X.bvh; the other files hold every actor
            per_actor = (".bvh", ".raw")
            outputs = [p for path in outputs for p in ([path.with_name(f"{path.stem}_{actor}{path.suffix}")
                                                          for actor, _, _ in actors] if path.suffix in per_actor else [path])]
        plans.append(TakePlan(take, name, arguments, outputs, out / f"{name}.{command}.txt"))
    if not overwrite:
        existing = [p for plan in plans for p in (*plan.outputs, plan.report) if p.exists()]
        if existing:
            listed = ", ".join(p.name for p in existing[:5]) + (", ..." if len(existing) > 5 else "")
            raise FileExistsError(f"{len(existing)} of the batch's files exist in {out} ({listed}): pass --overwrite "
                                  "or choose another --out")
    return plans


# The commands print to the process's stdout, which a task captures: a worker process with several
# threads runs its takes one after another (start workers with --nthreads 1 to use every core).
_one_take_at_a_time = threading.Lock()


def run_take(arguments: list[str]) -> tuple[int, str | None, str, float]:
    """In a worker: `irmocap ARGUMENTS...` as the command line runs it, in this process. Returns
    (exit code, the one-line error or None, what it printed to stdout, seconds)."""
    import click

    from .cli import main

    printed, progress = io.StringIO(), io.StringIO()
    with _one_take_at_a_time, contextlib.redirect_stdout(printed), contextlib.redirect_stderr(progress):
        started = time.perf_counter()
        error = None
        try:
            returned = main.main(arguments, prog_name="irmocap", standalone_mode=False)
            exit_code = returned if isinstance(returned, int) else 0
        except click.ClickException as failure:
            exit_code, error = failure.exit_code, failure.format_message()
        except click.exceptions.Abort:
            exit_code, error = 1, "aborted"
        except SystemExit as stop:  # --min-complete's exit code 3, Ctrl-C's 130: the outputs are written
            exit_code = stop.code if isinstance(stop.code, int) else 1
        except Exception as failure:  # noqa: BLE001 - an engine bug in one take must not stop the batch
            exit_code, error = 1, f"{type(failure).__name__}: {failure}"
        seconds = time.perf_counter() - started
    return exit_code, error, printed.getvalue(), seconds


def write_whole(path: Path, text: str) -> None:
    """`text` to `path` through a temporary name and a rename: never a half-written file."""
    partial = path.with_name(f".{path.name}.{os.getpid()}.partial")
    try:
        partial.write_text(text)
        os.replace(partial, path)
    finally:
        partial.unlink(missing_ok=True)


def require_distributed():
    """The distributed module, or ImportError saying how to install it."""
    try:
        import distributed
    except ImportError:
        raise ImportError(f"irmocap batch needs Dask distributed: {INSTALL_HINT}") from None
    return distributed


@contextlib.contextmanager
def dask_client(scheduler: str | None, workers: int):
    """A client of the scheduler at `scheduler`, or of a local cluster of `workers` single-threaded
    worker processes (the engine releases the GIL, but each take's report is captured per process)."""
    distributed = require_distributed()
    if scheduler is not None:
        try:
            client = distributed.Client(scheduler)  # waits distributed.comm.timeouts.connect (Dask's config)
        except (OSError, TimeoutError) as error:
            raise ConnectionError(f"no Dask scheduler answers at {scheduler} ({error}): start one (dask scheduler, "
                                  "then dask worker ADDRESS --nthreads 1 on each host) or leave out --scheduler for "
                                  "a local cluster") from None
        with client:
            yield client
        return
    import logging

    with distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=logging.CRITICAL) as cluster, distributed.Client(cluster) as client:
        yield client


def batch(command: str, takes: Iterable[str | Path], out: str | Path, *, models: str | Path | None = None,
          mocap: str | Path | None = None, rig: str | Path | None = None, formats: Sequence[str] = (),
          overwrite: bool = False, min_complete_pct: float | None = None, scheduler: str | None = None,
          workers: int | None = None, actors: Sequence[tuple[str, str | Path, str | Path]] = (),
          on_result: Callable[[TakeResult], None] | None = None) -> list[TakeResult]:
    """Runs `irmocap COMMAND` on every take, one Dask task each, and returns each take's result in
    the order of `takes` (`on_result` is called as each one ends, in the order they end).

    command: "replay", "label" or "export"; takes: trial files (label) or session folders;
    out: the folder for every take's outputs (created if missing); formats: the extensions to write
    (label: exactly one, export: one or more, replay: none, its report is the result); models,
    mocap, rig, min_complete_pct, overwrite: as the single command's options. scheduler: a running
    Dask scheduler's address, else a local cluster of `workers` processes (default: one per core,
    at most one per take)."""
    plans = plan_batch(command, takes, out, models=models, mocap=mocap, rig=rig, formats=formats, actors=actors,
                       overwrite=overwrite, min_complete_pct=min_complete_pct)
    if scheduler is not None and workers is not None:
        raise ValueError("--workers sizes the local cluster: a running --scheduler has the workers started for it")
    require_distributed()  # before the out folder is made
    folder = Path(out).absolute()
    if folder.exists() and not folder.is_dir():
        raise ValueError(f"--out {folder} is a file: give a folder for the takes' outputs")
    folder.mkdir(parents=True, exist_ok=True)
    if workers is None:
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
        workers = min(cores, len(plans))
    results: dict[int, TakeResult] = {}
    with dask_client(scheduler, workers) as client:
        import distributed

        futures = {client.submit(run_take, plan.arguments, pure=False): index for index, plan in enumerate(plans)}
        for future in distributed.as_completed(futures):
            index = futures[future]
            plan = plans[index]
            try:
                exit_code, error, report, seconds = future.result()
            except Exception as failure:  # noqa: BLE001 - the worker died (a crash) or cannot import irmocap
                exit_code, error, report, seconds = 1, f"the task failed on its worker: {type(failure).__name__}: " \
                                                       f"{failure}", "", 0.0
            written = error is None
            if written:
                write_whole(plan.report, report)
            result = TakeResult(plan.take, plan.name, exit_code, error,
                                [p for p in (*plan.outputs, plan.report) if written and p.exists()], report, seconds)
            results[index] = result
            if on_result is not None:
                on_result(result)
    return [results[i] for i in range(len(plans))]


__all__ = ["BATCH_COMMANDS", "TakeResult", "batch", "plan_batch", "run_take"]
