"""``irmocap mask``: learn each camera's static reflections from a recording of the empty volume."""

from __future__ import annotations

from pathlib import Path

import click

from .. import _core
from .common import (check_output_writable, check_session_folder, console, exit_interrupted, frames_progress,
                     friendly_errors, progress_callback, table)


def mask_table(title: str, rig: _core.Rig, cameras=None):
    """One row per camera: masked regions, rectangles and pixels (and, from a learning run, the
    spots left unmasked because they move)."""
    columns = ["Camera", "regions", "rectangles", "masked pixels", "% of image"]
    if cameras is not None:
        columns.append("moving, unmasked")
    t = table(title, columns)
    for c in range(len(rig)):
        camera = rig[c]
        rects = camera.mask
        pixels = camera.masked_pixels
        area = camera.model.width * camera.model.height
        row = [camera.name, str(cameras[c].static_regions) if cameras is not None else "-", str(len(rects)),
               str(pixels), f"{100.0 * pixels / area:.2f}"]
        if cameras is not None:
            row.append(str(cameras[c].moving_spots))
        t.add_row(*row)
    return t


@click.command()
@click.argument("session", type=click.Path(path_type=Path))
@click.option("--out", "out", required=True, type=click.Path(path_type=Path), help="The rig.toml to write, with the masks.")
@click.option("--rig", "rig_path", type=click.Path(path_type=Path), default=None,
              help="Add the masks to this rig (cameras matched by name) instead of the session's own rig.")
@click.option("--threshold", default=_core.BlobDetectorOptions().threshold, show_default=True,
              type=click.IntRange(1, 255), help="The detector's threshold: pixels at or above it are bright.")
@click.option("--margin-px", default=_core.StaticMaskOptions().margin_px, show_default=True,
              type=click.IntRange(0, 50), help="Grow each static region by this many pixels (jitter, halo).")
@click.option("--min-empty-frames", default=25, show_default=True, type=click.IntRange(min=1),
              help="Refuse unless at least this many frames show the empty volume.")
@click.option("--overwrite", is_flag=True, help="Replace --out if it exists.")
@friendly_errors
def mask(session: Path, out: Path, rig_path: Path | None, threshold: int, margin_px: int, min_empty_frames: int,
         overwrite: bool) -> None:
    """Mask static reflections: learn each camera's static bright regions from the empty volume.

    SESSION is a recording (`irmocap record`) of a few seconds of the empty volume with the cameras
    and strobes as they will capture: shiny surfaces, other cameras' strobe rings, lamps and hot
    pixels show as bright spots that never move. Their pixels, grown by --margin-px, become each
    camera's mask in the rig: detection ignores them, and a marker passing beside one is centred on
    its whole disc. A spot that stays but sways (someone standing in the volume) is not masked.

    \b
    Examples:
      irmocap record --source aravis --seconds 3 --out recordings/empty
      irmocap mask recordings/empty --rig studio/rig.toml --out studio/rig.toml --overwrite
    """
    check_session_folder(session, "the folder `irmocap record` wrote while the volume was empty")
    check_output_writable(out, overwrite)
    options = _core.StaticMaskOptions(threshold=threshold, margin_px=margin_px)
    target = _core.Rig.load(rig_path) if rig_path is not None else None
    with frames_progress("reading the empty volume") as progress:
        task = progress.add_task("reading the empty volume", total=None, rate="")
        read = progress_callback(progress, task)
        try:
            learnt = _core.learn_session_mask(session, options, min_empty_frames, progress=read)
        except KeyboardInterrupt:
            learnt = None
    if learnt is None:
        exit_interrupted(f"after reading {read.done} frames of the empty volume: {out} not written")
    rig = learnt.apply_to(target) if target is not None else learnt.rig
    console.print(mask_table(f"static reflections masked ({learnt.empty_frames} of {learnt.frames} frames empty)",
                             learnt.rig, learnt.cameras))
    for c, result in enumerate(learnt.cameras):
        if result.moving_spots:
            console.print(f"[yellow]{learnt.rig[c].name}: {result.moving_spots} bright spot(s) stayed but moved: markers "
                          "in the volume? They are not masked.")
    rig.save(out)
    console.print(f"rig with masks -> {out}; `irmocap replay SESSION --rig {out}` lists them")
