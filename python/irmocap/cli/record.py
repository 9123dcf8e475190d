"""``irmocap record``: record a session folder (lossless PNG or FFV1) from a replayed session, the
simulator or V4L2 cameras, while the pipeline tracks; progress, then a summary table."""

from __future__ import annotations

import math
import time
from pathlib import Path

import click

from .. import _core
from .common import console, exit_interrupted, frames_progress, frames_text, friendly_errors, refuse_overwrite, table

#: Frame sets the recorder's queue holds (the source's pool is sized to match).
QUEUE_FRAMES = 24


def _check_source(source: str) -> str:
    """Usage errors in --source (exit code 2) before anything is opened; returns the spec to open."""
    scheme, sep, rest = source.partition(":")
    if scheme == "dds" and sep:
        raise click.BadParameter("camera nodes send blobs, not images: record on each camera host with `irmocap node "
                                 "... --record FOLDER` (lossless; it replays to the same blobs)", param_hint="--source")
    if source == "synthetic" or (sep and scheme in ("synthetic", "v4l2")):
        return source
    if sep and scheme != "replay":
        raise click.BadParameter(f"unknown source '{source}': use replay:<folder>, synthetic[:...] or "
                                 "v4l2:/dev/video0[,/dev/video1]", param_hint="--source")
    folder = Path(rest if sep else source)
    if not str(rest if sep else source):
        raise click.BadParameter("replay: needs a session folder, e.g. replay:recordings/walk", param_hint="--source")
    if not folder.is_dir():
        raise click.BadParameter(f"{folder}: no such session folder (record one, or check the path)",
                                 param_hint="--source")
    if not (folder / "session.toml").is_file():
        raise click.BadParameter(f"{folder}: not a session folder (it has no session.toml)", param_hint="--source")
    return f"replay:{folder}"


def _is_live(source: str) -> bool:
    return source.startswith("v4l2:")


@click.command()
@click.option("--source", required=True,
              help="replay:<session folder>, synthetic[:cameras=2,width=640,height=480,fps=120,frames=1200] or "
                   "v4l2:/dev/video0[,/dev/video1][?format=GREY&width=640&height=480&fps=120].")
@click.option("--out", "out", required=True, type=click.Path(path_type=Path), help="The session folder to write.")
@click.option("--frames", type=click.IntRange(min=1), default=None, help="Record this many frame sets.")
@click.option("--seconds", type=click.FloatRange(min=0.0, min_open=True), default=None,
              help="Record this long (seconds x the source's frame rate frame sets).")
@click.option("--format", "storage", type=click.Choice(["png", "ffv1"]), default="png", show_default=True,
              help="png: one 8-bit grey PNG per camera and frame; ffv1: one lossless FFV1 video per camera.")
@click.option("--rig", "rig", type=click.Path(path_type=Path), default=None,
              help="rig.toml of the cameras (default: the replayed session's or the simulator's rig; for V4L2 a "
                   "nominal uncalibrated rig).")
@click.option("--png-level", type=click.IntRange(0, 12), default=1, show_default=True,
              help="PNG deflate level, 0 = stored (fastest, largest) .. 12 (smallest, slowest).")
@click.option("--overwrite", is_flag=True, help="Replace --out if it exists.")
@friendly_errors
def record(source: str, out: Path, frames: int | None, seconds: float | None, storage: str, rig: Path | None,
           png_level: int, overwrite: bool) -> None:
    """Record a session folder while tracking runs.

    The pipeline (detection, reconstruction) runs as usual; every frame set it sees is written by
    writer threads off the frame thread. From a live source, frames the disk cannot keep up with are
    dropped for the recording and listed in <out>/dropped.csv (the tracking never waits); from a
    replayed or simulated source the recording waits instead and is complete. A full disk stops the
    recording cleanly: the frames written so far stay a valid session (exit code 1). So does Ctrl-C
    (exit code 130).

    \b
    Examples:
      irmocap record --source replay:recordings/walk --out takes/walk-copy --format ffv1
      irmocap record --source synthetic:cameras=4 --out takes/sim --frames 600
      irmocap record --source v4l2:/dev/video0,/dev/video2?format=GREY&fps=120 --out takes/wand --seconds 30
    """
    source = _check_source(source)
    if frames is not None and seconds is not None:
        raise click.UsageError("give --frames or --seconds, not both")
    refuse_overwrite(out, overwrite)
    live = _is_live(source)
    options = _core.SourceOptions()
    options.queue_size = 4
    options.pool_size = options.queue_size + QUEUE_FRAMES + 4  # the recorder holds pooled buffers
    session = _core.Session(source=source, rig=str(rig) if rig else "", source_options=options,
                            allow_nominal_rig=rig is None)
    fps = session.nominal_fps
    total = session.frame_count
    if seconds is not None:
        frames = max(1, math.ceil(seconds * fps))
    if frames is None and total is None:
        console.print("[yellow]recording until Ctrl+C (give --frames or --seconds to stop by itself)")
    if frames is not None and total is not None and frames > total:
        console.print(f"[yellow]the source has {total} frames; recording all of them")
        frames = total
    wanted = frames if frames is not None else total
    recording = _core.Recording(out, storage=storage, frames=frames, overwrite=overwrite, png_level=png_level,
                                queue_frames=QUEUE_FRAMES, wait_when_full=not live)
    session.add_module(recording)
    if rig is None and live:
        console.print("[yellow]no --rig: the recording carries a nominal uncalibrated rig.toml; calibrate it with "
                      "`irmocap calibrate wand`")
    interrupted = False
    started = time.perf_counter()
    with frames_progress("recording") as progress:
        task = progress.add_task("recording", total=wanted, rate="")
        try:
            with session:
                for i, _ in enumerate(session, start=1):
                    if i % 10 == 0 or recording.done:
                        status = recording.status
                        elapsed = max(time.perf_counter() - started, 1e-9)
                        progress.update(task, completed=status["written"],
                                        rate=f"{status['written'] / elapsed:6.0f} frames/s, {status['dropped']} dropped")
                    if recording.done:
                        break
        except KeyboardInterrupt:
            interrupted = True
        finally:
            session.close()
            status = recording.finish()
            progress.update(task, completed=status["written"])
    _summary(status, storage=storage, elapsed=time.perf_counter() - started)
    if status["stopped_early"]:
        raise click.ClickException(f"the recording stopped early: {status['error']} "
                                   f"({status['written']} frames are in {out})")
    if interrupted:
        of_wanted = f" of {wanted}" if wanted else ""
        exit_interrupted(f"after {status['written']}{of_wanted} frames: {out} kept as a complete session of "
                         f"{frames_text(status['written'])}")


def _summary(status: dict, storage: str, elapsed: float) -> None:
    t = table(f"recorded {status['folder']}", ["What", "value"])
    t.add_row("frames recorded", str(status["written"]))
    t.add_row("frames dropped (writers behind)", str(status["dropped"]))
    t.add_row("frames the source lost", str(status["source_lost"]))
    t.add_row("camera images missing (recorded black)", str(status["blank_images"]))
    if storage == "png":
        t.add_row("MB written", f"{status['bytes_written'] / 1e6:.1f}")
        t.add_row("images stored uncompressed (writers behind)", str(status["stored_uncompressed"]))
    cpu = status["writer_cpu_s"]
    t.add_row("writer threads (cameras)", ", ".join(str(len(c)) for c in status["writer_cameras"]))
    t.add_row("writer CPU s", ", ".join(f"{s:.2f}" for s in cpu))
    t.add_row("wall s", f"{elapsed:.2f}")
    if status["dropped"] or status["source_lost"] or status["blank_images"]:
        t.add_row("dropped.csv", "lists every frame not recorded as captured")
    console.print(t)
