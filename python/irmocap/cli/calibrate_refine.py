"""``irmocap calibrate refine``: a camera that moved gets its new pose from an ordinary take (no wand),
the others holding the world, as OptiTrack's continuous calibration does (issue 19, item 4)."""

from __future__ import annotations

from pathlib import Path

import click

from .. import _core
from .common import (check_output_writable, check_session_folder, console, exit_interrupted, frames_progress,
                     friendly_errors, progress_callback, table)


def default_out(rig_path: Path) -> Path:
    """rig.toml -> rig.refined.toml beside it (the rig itself is replaced only when asked)."""
    return rig_path.with_name(f"{rig_path.stem}.refined{rig_path.suffix or '.toml'}")


@click.command()
@click.argument("session", type=click.Path(path_type=Path))
@click.option("--rig", "rig_path", required=True, type=click.Path(path_type=Path),
              help="The rig the take was captured with (one camera of it has moved).")
@click.option("--out", "out", type=click.Path(path_type=Path), default=None,
              help="Where to write the refined rig [default: RIG.refined.toml beside --rig].")
@click.option("--camera", "cameras", multiple=True,
              help="Re-estimate this camera (repeatable): one that moved before the take began. Without it, "
                   "the cameras the drift watch names during the take, from the frames after the move.")
@click.option("--overwrite", is_flag=True, help="Replace --out if it exists (or --rig itself, with --out RIG).")
@friendly_errors
def refine(session: Path, rig_path: Path, out: Path | None, cameras: tuple[str, ...], overwrite: bool) -> None:
    """Re-estimate a moved camera's pose from an ordinary capture, no wand.

    SESSION is any recorded take with markers moving through the volume (a subject walking will
    do). The cameras that stayed in place reconstruct the markers and hold the world and its scale;
    only the moved camera's pose changes. Which camera moved, and from which frame on, comes from
    the same watch that names it live (`irmocap replay` shows it); --camera names it instead (then
    every frame is used). Needs 3 or more cameras: two must stay fixed.

    Prints what moved and by how much; writes the rig to --out (never over an existing file
    without --overwrite).

    \b
    Examples:
      irmocap calibrate refine takes/walk --rig rig.toml              # -> rig.refined.toml
      irmocap calibrate refine takes/walk --rig rig.toml --camera cam3 --out rig.toml --overwrite
    """
    check_session_folder(session, "a take `irmocap record` wrote")
    if not rig_path.is_file():
        raise click.ClickException(f"--rig {rig_path} does not exist: give the rig.toml the take was captured with")
    out = out or default_out(rig_path)
    check_output_writable(out, overwrite)  # before the take is read, not after
    rig = _core.Rig.load(rig_path)
    with frames_progress("detecting") as progress:
        task = progress.add_task("detecting", total=None, rate="")
        detected = progress_callback(progress, task)
        try:
            result = _core.refine_camera_poses(session, rig, list(cameras), progress=detected)
        except KeyboardInterrupt:
            result = None
    if result is None:
        exit_interrupted(f"while reading the take, after {detected.done} frames: {out} not written")
    how = (f"named by the drift watch; frames from {result['from_s']:.2f} s on" if result["named_by_drift"]
           else "named with --camera; every frame")
    t = table(f"refined ({how}: {result['frames_used']} of {result['frames']} frames, {result['points']} markers)",
              ["Camera", "moved mm", "turned deg", "observations", "rms px before", "rms px after"])
    for c in result["cameras"]:
        t.add_row(c["name"], f"{c['moved_mm']:.2f}", f"{c['turned_deg']:.3f}", str(c["observations"]),
                  f"{c['rms_before_px']:.3f}", f"{c['rms_after_px']:.3f}")
    console.print(t)
    if not result["converged"]:
        console.print("[yellow]the adjustment stopped before it converged; the pose may be rough")
    result["rig"].save(out)
    console.print(f"rig -> {out}")
