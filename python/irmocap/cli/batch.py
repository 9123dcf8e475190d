"""``irmocap batch replay|label|export``: one of those commands over many takes on Dask distributed,
one task per take (irmocap.batches), a progress bar over the takes and a table of how each ended."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Callable

import click
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from ..batches import EXIT_BELOW_MIN_COMPLETE, LABEL_FORMATS, TakeResult, batch as run_batch
from .common import console, exit_interrupted, friendly_errors, parse_actor_options, table
from .quality import min_complete_option


def batch_options(command: Callable) -> Callable:
    """--out DIR, --scheduler, --workers, --overwrite: what every batch subcommand takes."""
    command = click.option("--overwrite", is_flag=True, help="Replace the takes' existing outputs in --out.")(command)
    command = click.option("--workers", type=click.IntRange(min=1), default=None,
                           help="Local cluster: worker processes (default: one per core, at most one per "
                                "take).")(command)
    command = click.option("--scheduler", default=None, metavar="ADDRESS",
                           help="A running Dask scheduler (tcp://HOST:8786) instead of a local cluster; its workers "
                                "need irmocap and must see the takes and --out at the same paths.")(command)
    command = click.option("--out", required=True, type=click.Path(path_type=Path),
                           help="The folder for every take's outputs, named after the take (created if "
                                "missing).")(command)
    return command


def actor_options(command: Callable) -> Callable:
    command = click.option("--rig", type=click.Path(path_type=Path), default=None,
                           help="rig.toml to use instead of each session's own.")(command)
    command = click.option("--actor", "actors", multiple=True, metavar="NAME=MODELS,MOCAP",
                           callback=parse_actor_options,
                           help="One of several actors: NAME=models.toml,actor.mocap (repeat for each; instead of "
                                "--models and --mocap; export: BVH, TAKE_NAME.bvh per actor, and C3D).")(command)
    command = click.option("--mocap", type=click.Path(path_type=Path), default=None,
                           help="The actor's .mocap configuration (needs --models): fits the skeleton.")(command)
    return click.option("--models", type=click.Path(path_type=Path), default=None,
                        help="models.toml with the rigid models to recognize.")(command)


def takes_argument(command: Callable) -> Callable:
    return click.argument("takes", nargs=-1, required=True, type=click.Path(path_type=Path))(command)


@click.group()
def batch() -> None:
    """Run replay, label or export over many takes at once, on Dask distributed.

    One task per take, on a local cluster sized to the machine (or a running scheduler with
    --scheduler tcp://HOST:8786). Each take's outputs land in --out, named after the take, beside
    TAKE.COMMAND.txt, the report the single command prints; they are the files `irmocap COMMAND`
    writes for that take alone. A take that fails is listed with its error while the others go on;
    the exit code is then 1 (3 when every take ran but some are below --min-complete).

    \b
    Examples:
      irmocap batch label trials/*.c3d --models actor/models.toml --mocap actor/actor.mocap --out labelled
      irmocap batch export takes/* --models actor/models.toml --mocap actor/actor.mocap --format bvh --out exported
      irmocap batch replay takes/* --out reports --scheduler tcp://192.168.1.10:8786
    """


@batch.command("label")
@takes_argument
@click.option("--models", type=click.Path(path_type=Path), help="models.toml of the actor's rigid models.")
@click.option("--mocap", type=click.Path(path_type=Path), help="The actor's .mocap configuration.")
@click.option("--actor", "actors", multiple=True, metavar="NAME=MODELS,MOCAP", callback=parse_actor_options,
              help="One of several actors in every trial: NAME=models.toml,actor.mocap (repeat for each; instead of "
                   "--models and --mocap; bvh, raw: TRIAL_NAME.bvh per actor; c3d, trc, csm: every actor's joints "
                   "as NAME:joint).")
@click.option("--format", "output_format", type=click.Choice([f[1:] for f in LABEL_FORMATS]), default="bvh",
              show_default=True, help="The labelled skeleton's format, one file per trial.")
@min_complete_option
@batch_options
@friendly_errors
def batch_label(takes: tuple[Path, ...], models: Path | None, mocap: Path | None, actors: tuple, output_format: str,
                min_complete_pct: float | None, out: Path, scheduler: str | None, workers: int | None,
                overwrite: bool) -> None:
    """Label every TRIAL (C3D or TRC files) as `irmocap label` does, one task each.

    \b
    Example:
      irmocap batch label trials/*.c3d --models actor/models.toml --mocap actor/actor.mocap --out labelled --format trc
    """
    run("label", takes, out, scheduler, workers, models=models, mocap=mocap, formats=[output_format],
        overwrite=overwrite, min_complete_pct=min_complete_pct, actors=actors)


@batch.command("export")
@takes_argument
@actor_options
@click.option("--format", "formats", multiple=True, required=True,
              type=click.Choice(["c3d", "trc", "csm", "bvh", "raw"]),
              help="A format to write per take (repeat for several): C3D needs --models, the others --mocap too.")
@min_complete_option
@batch_options
@friendly_errors
def batch_export(takes: tuple[Path, ...], models: Path | None, mocap: Path | None, rig: Path | None, actors: tuple,
                 formats: tuple[str, ...], min_complete_pct: float | None, out: Path, scheduler: str | None,
                 workers: int | None, overwrite: bool) -> None:
    """Replay every SESSION folder and export it as `irmocap export` does, one task each.

    \b
    Example:
      irmocap batch export takes/* --models actor/models.toml --mocap actor/actor.mocap --format bvh --out exported
    """
    run("export", takes, out, scheduler, workers, models=models, mocap=mocap, rig=rig, actors=actors, formats=formats,
        overwrite=overwrite, min_complete_pct=min_complete_pct)


@batch.command("replay")
@takes_argument
@actor_options
@min_complete_option
@batch_options
@friendly_errors
def batch_replay(takes: tuple[Path, ...], models: Path | None, mocap: Path | None, rig: Path | None, actors: tuple,
                 min_complete_pct: float | None, out: Path, scheduler: str | None, workers: int | None,
                 overwrite: bool) -> None:
    """Replay every SESSION folder as `irmocap replay` does, one task each; each take's summary
    (models found, skeleton complete, cameras that moved) goes to --out/TAKE.replay.txt.

    \b
    Example:
      irmocap batch replay takes/* --models actor/models.toml --mocap actor/actor.mocap --out reports
    """
    run("replay", takes, out, scheduler, workers, models=models, mocap=mocap, rig=rig, actors=actors, overwrite=overwrite,
        min_complete_pct=min_complete_pct)


def run(command: str, takes: tuple[Path, ...], out: Path, scheduler: str | None, workers: int | None,
        **options) -> None:
    """The batch with a progress bar over the takes (a failing take printed as it ends), then the
    table of every take; exit code 1 when a take failed, 3 when some are below --min-complete."""
    progress = Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                        TextColumn("{task.fields[failed]}"), TimeElapsedColumn(), console=Console(stderr=True))
    started = time.perf_counter()
    failed = 0

    def ended(result: TakeResult) -> None:
        nonlocal failed
        if result.error is not None:
            failed += 1
            where = "" if str(result.take) in result.error else f"{result.take}: "
            progress.console.print(f"[red]{where}{result.error}", soft_wrap=True)
        progress.update(task, advance=1, failed=f"{failed} failed" if failed else "")

    try:
        with progress:
            task = progress.add_task(f"batch {command}", total=len(takes), failed="")
            results = run_batch(command, takes, out, scheduler=scheduler, workers=workers, on_result=ended, **options)
    except KeyboardInterrupt:
        ended_takes = int(progress.tasks[0].completed) if progress.tasks else 0
        exit_interrupted(f"after {ended_takes} of {len(takes)} takes: their files are in {out}; a take still running "
                         "wrote its files whole or not at all")
    except (ImportError, ConnectionError) as error:
        raise click.ClickException(str(error)) from None
    except ValueError as error:
        raise click.UsageError(str(error)) from None
    elapsed = time.perf_counter() - started
    summary = table(f"batch {command}: {len(results)} takes in {elapsed:.1f} s -> {out}",
                    ["Take", "result", "skeleton complete", "seconds", "Outputs or error"])
    below = [r for r in results if r.exit_code == EXIT_BELOW_MIN_COMPLETE and r.error is None]
    failed = [r for r in results if not r.ok and r not in below]
    for r in results:
        outcome = "ok" if r.ok else "below gate (3)" if r in below else f"failed ({r.exit_code})"
        files = [p.name for p in r.outputs[:-1]] or [p.name for p in r.outputs]  # the report last: shown alone
        detail = (r.error or f"exit code {r.exit_code}") if r in failed else ", ".join(files)
        summary.add_row(r.name, outcome, r.skeleton_complete or "", f"{r.seconds:.1f}", detail)
    console.print(summary)
    if failed:
        console.print(f"[red]{len(failed)} of {len(results)} takes failed: "
                      + "; ".join(f"{r.name}: {r.error or f'exit code {r.exit_code}'}" for r in failed), soft_wrap=True)
        raise SystemExit(1)
    if below:
        console.print(f"[yellow]{len(below)} of {len(results)} takes are below --min-complete (their outputs are "
                      "kept): " + ", ".join(r.name for r in below), soft_wrap=True)
        raise SystemExit(EXIT_BELOW_MIN_COMPLETE)
