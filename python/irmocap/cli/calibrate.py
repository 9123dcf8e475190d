"""``irmocap calibrate``: intrinsics from board images, extrinsics from a wand wave, the floor
(L-frame) and the accuracy check, each ending with a report (SYSTEM.md §3)."""

from __future__ import annotations

from pathlib import Path

import click

from .. import _core
from .common import (check_output_writable, check_session_folder, console, exit_interrupted, frames_progress,
                     friendly_errors, progress_callback, table)

# Exit code of `calibrate check` when the rig has drifted (1 is an error, 2 a usage error).
EXIT_DRIFTED = 3


@click.group()
def calibrate() -> None:
    """Calibrate cameras: intrinsics, wand, floor, check.

    \b
    Example, a full calibration:
      irmocap calibrate intrinsics boards/cam0 --board 9x6 --square-mm 25 --rig rig.toml --camera cam0
      irmocap calibrate wand recordings/wand --wand-mm 500 --out rig.toml
      irmocap calibrate floor recordings/lframe --rig rig.toml
      irmocap calibrate check recordings/wand2 --rig rig.toml --wand-mm 500
    """


def _parse_board(text: str) -> tuple[int, int]:
    try:
        x, y = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise click.BadParameter(f"'{text}' is not COLSxROWS of inner corners, e.g. 9x6") from None
    return x, y


@calibrate.command()
@click.argument("images", type=click.Path(path_type=Path))
@click.option("--board", default="9x6", show_default=True, help="Inner corners of the chessboard, COLSxROWS.")
@click.option("--square-mm", default=25.0, show_default=True, type=float, help="Side of one square in mm.")
@click.option("--rig", "rig_path", required=True, type=click.Path(path_type=Path),
              help="rig.toml to write the intrinsics into (created if missing; other cameras are kept).")
@click.option("--camera", required=True, help="Name of the camera the images come from.")
@friendly_errors
def intrinsics(images: Path, board: str, square_mm: float, rig_path: Path, camera: str) -> None:
    """Focal length, principal point and lens distortion of one camera from board images.

    IMAGES is a folder of images (PNG, JPG, ...) of a printed chessboard seen from many angles:
    tilt it, move it into the corners, 15-30 views. Blurred, duplicate and unusable views are
    rejected with the reason. The camera's pose in an existing rig is kept.

    \b
    Example:
      irmocap calibrate intrinsics boards/cam0 --board 9x6 --square-mm 25 --rig rig.toml --camera cam0
    """
    cols, rows = _parse_board(board)
    check_output_writable(rig_path, overwrite=True, option="--rig")  # the rig is updated in place
    files = _core.list_image_files(images) if images.is_dir() else [images]
    pictures = []
    try:
        with frames_progress("reading images") as progress:
            task = progress.add_task("reading images", total=len(files), rate="")
            for f in files:
                pictures.extend(_core.read_grey_images([f]))
                progress.advance(task)
    except KeyboardInterrupt:
        exit_interrupted(f"after reading {len(pictures)} of {len(files)} images: {rig_path} not changed")
    result = _core.calibrate_intrinsics(pictures, _core.CalibrationBoard(cols, rows, square_mm))
    views = table(f"{camera}: {result.num_used_views} of {len(files)} images used", ["Image", "status", "rms px", "Reason"])
    for f, view in zip(files, result.views):
        views.add_row(Path(f).name, str(view.status), f"{view.rms_px:.3f}" if view.found else "-", view.reason or "")
    console.print(views)
    for line in list(result.errors) + list(result.warnings):
        console.print(f"[yellow]{line}")
    if not result.ok:
        raise click.ClickException(result.errors[0] if result.errors else "the calibration failed")
    m = result.camera_model
    cameras = list(_core.Rig.load(rig_path).cameras) if rig_path.exists() else []
    replaced = False
    for i, c in enumerate(cameras):
        if c.name == camera:
            cameras[i] = _core.Camera(camera, m, c.rotation, c.translation)
            # The camera's reflection mask (`irmocap mask`) is the same camera's: it is kept.
            if c.masked_pixels > 0:
                try:
                    cameras[i].mask = c.mask
                except ValueError as e:
                    raise click.ClickException(
                        f"{camera}'s reflection mask in {rig_path} does not fit the new intrinsics' "
                        f"{m.width}x{m.height} image ({e}); {rig_path} not changed: learn the mask again "
                        "(irmocap mask) after removing it from the rig") from None
            replaced = True
    if not replaced:
        import numpy as np

        cameras.append(_core.Camera(camera, m, np.eye(3), np.zeros(3)))
    for c in cameras:
        if c.name == camera:
            c.intrinsics_source = "board"  # `calibrate wand --intrinsics auto` keeps these
    _core.Rig(cameras).save(rig_path)
    console.print(f"fx {m.fx:.2f}  fy {m.fy:.2f}  cx {m.cx:.2f}  cy {m.cy:.2f}  distortion "
                  f"{' '.join(f'{d:.5f}' for d in m.distortion)}  RMS {result.rms_px:.3f} px -> {rig_path}")


def _intrinsics_cell(c) -> str:
    """What happened to a camera's intrinsics, e.g. 'refined: f 1000.2 (-9.1 %, sd 0.02 %), corners sd 0.09 px'."""
    if not c.intrinsics_refined:
        return f"held ({c.intrinsics_source or 'as given'})"
    u, before, after = c.uncertainty, c.intrinsics_before, c.intrinsics_after
    change = 100.0 * (after.fx / before.fx - 1.0)
    cell = (f"refined: f {after.fx:.1f} ({change:+.1f} %, sd {100.0 * u.focal_sd_px / after.fx:.2f} %), "
            f"c {after.cx:.1f},{after.cy:.1f}, k1 {after.distortion[0]:.3f}, corners sd {u.corner_sd_px:.2f} px")
    return cell if c.intrinsics_determined else cell + " [yellow](weak)"


def _pose_cell(c) -> str:
    """How well the wave determined a camera's pose, e.g. 'cam1 0.31 mm 0.014°' (expected errors)."""
    u = c.pose_uncertainty
    cell = f"{c.name} {u.centre_sd_mm:.2f} mm {u.rotation_sd_deg:.3f}°"
    return cell if c.pose_determined else f"[yellow]{cell} (weak)[/yellow]"


def _print_report(report) -> None:
    t = table(f"calibration: {report.status} ({report.frames_used} of {report.frames_total} frames used)",
              ["Camera", "frames", "observations", "outliers", "rms px", "coverage", "intrinsics"])
    for c in report.cameras:
        t.add_row(c.name, str(c.frames_seen), str(c.observations), str(c.outliers), f"{c.rms_px:.3f}",
                  f"{c.coverage_fraction * 9:.0f}/9", _intrinsics_cell(c))
    console.print(t)
    if any(c.pose_uncertainty.estimated for c in report.cameras):
        console.print("poses, expected error relative to the rig: "
                      + ", ".join(_pose_cell(c) for c in report.cameras if c.pose_uncertainty.estimated))
    if report.wand.frames:
        w = report.wand
        console.print(f"wand: {w.frames} frames, mean {w.mean_mm:.3f} mm, SD {w.sd_mm:.3f} mm, RMS error "
                      f"{w.rms_error_mm:.3f} mm, max {w.max_error_mm:.3f} mm")
    for reason in report.reasons:
        console.print(f"[yellow]{reason}")


@calibrate.command()
@click.argument("session", type=click.Path(path_type=Path))
@click.option("--wand-mm", type=float, default=None,
              help="Distance between the wand's two markers in mm; omit with --single-marker.")
@click.option("--single-marker", is_flag=True, help="One marker was waved (the scale then comes from `floor`).")
@click.option("--out", "out", required=True, type=click.Path(path_type=Path), help="The calibrated rig.toml.")
@click.option("--overwrite", is_flag=True, help="Replace --out if it exists.")
@click.option("--intrinsics", "intrinsics_mode", type=click.Choice(["auto", "refine", "fixed"]), default="auto",
              show_default=True,
              help="Estimate focal length, principal point and k1 k2 from the wave: 'auto' for the cameras whose "
                   "intrinsics did not come from `calibrate intrinsics`, 'refine' for all, 'fixed' for none.")
@friendly_errors
def wand(session: Path, wand_mm: float | None, single_marker: bool, out: Path, overwrite: bool,
         intrinsics_mode: str) -> None:
    """Camera poses from a recorded wand wave.

    SESSION is a recorded session folder (its rig.toml gives the cameras' intrinsics). Wave the wand
    through the whole volume so that every camera sees it everywhere in its image, 300+ frames
    (cameras that share the wand only with their neighbours, as in a ring, need several times
    longer: the report gives each pose's expected error and says how much longer to wave).
    Writes the rig (in the frame of one camera until `floor` is run) and, beside it,
    <rig>.report.json and <rig>.coverage.png.

    \b
    Example:
      irmocap calibrate wand recordings/wand --wand-mm 500 --out rig.toml
    """
    check_session_folder(session, "the wand wave `irmocap record` wrote")
    if single_marker == (wand_mm is not None):
        raise click.UsageError("give either --wand-mm LENGTH or --single-marker")
    if wand_mm is not None and wand_mm <= 0:
        raise click.BadParameter(f"the wand length must be > 0 mm, got {wand_mm}", param_hint="--wand-mm")
    check_output_writable(out, overwrite)  # before the session is read, not after
    with frames_progress("detecting") as progress:
        task = progress.add_task("detecting", total=None, rate="")
        detected = progress_callback(progress, task)
        try:
            recording = _core.read_wand_session(session, wand_mm or 0.0, progress=detected)
        except KeyboardInterrupt:
            recording = None
    if recording is None:
        exit_interrupted(f"while detecting the wand, after {detected.done} frames: {out} not written")
    options = _core.WandCalibrationOptions()
    options.intrinsics = intrinsics_mode
    result = _core.calibrate_wand(recording, options)
    _print_report(result.report)
    if not result.ok:
        raise click.ClickException("the calibration failed: " + (result.report.reasons[0] if result.report.reasons else ""))
    result.rig.save(out)
    result.report.save(out)
    console.print(f"rig -> {out} (report beside it); next: irmocap calibrate floor <lframe session> --rig {out}")


@calibrate.command()
@click.argument("session", type=click.Path(path_type=Path))
@click.option("--rig", "rig_path", required=True, type=click.Path(path_type=Path), help="rig.toml from `wand`.")
@click.option("--x-leg-mm", default=500.0, show_default=True, help="L-frame: corner to the X marker.")
@click.option("--y-leg-mm", default=300.0, show_default=True, help="L-frame: corner to the Y marker.")
@click.option("--marker-height-mm", default=0.0, show_default=True, help="Marker centres above the floor.")
@click.option("--scale", is_flag=True, help="Take the scale from the L-frame (after a single-marker calibration).")
@click.option("--out", "out", type=click.Path(path_type=Path), default=None, help="Write here instead of --rig.")
@friendly_errors
def floor(session: Path, rig_path: Path, x_leg_mm: float, y_leg_mm: float, marker_height_mm: float, scale: bool,
          out: Path | None) -> None:
    """Put the rig into the room frame with an L-frame lying in the volume.

    SESSION is a short recording of the still L-frame (three markers: the corner, the end of the
    X leg and the end of the Y leg). X and Y lie in its plane, Z points up, the origin is on the
    floor under the corner.

    \b
    Example:
      irmocap calibrate floor recordings/lframe --rig rig.toml --marker-height-mm 7
    """
    check_session_folder(session, "the L-frame take `irmocap record` wrote")
    rig = _core.Rig.load(rig_path)
    check_output_writable(out or rig_path, overwrite=True, option="--out" if out else "--rig")
    spec = _core.LFrameSpec(x_leg_mm, y_leg_mm, marker_height_mm)
    _, _, blobs = _core.detect_session_blobs(session)
    reference = _core.reference_from_lframe(rig, blobs, spec, scale)
    for reason in reference.reasons:
        console.print(f"[yellow]{reason}")
    if not reference.ok:
        raise click.ClickException("the floor could not be set: " + (reference.reasons[0] if reference.reasons else ""))
    aligned = reference.apply(rig)
    aligned.save(out or rig_path)
    console.print(f"L-frame: legs {reference.x_leg_mm * reference.scale:.1f} and {reference.y_leg_mm * reference.scale:.1f}"
                  f" mm, corner {reference.corner_angle_deg:.2f} deg -> {out or rig_path}")


@calibrate.command()
@click.argument("session", type=click.Path(path_type=Path))
@click.option("--rig", "rig_path", required=True, type=click.Path(path_type=Path), help="The rig to check.")
@click.option("--wand-mm", required=True, type=float, help="The wand's true length in mm.")
@click.option("--max-rms-mm", default=1.0, show_default=True, help="Wand length RMS error that counts as drift.")
@friendly_errors
def check(session: Path, rig_path: Path, wand_mm: float, max_rms_mm: float) -> None:
    """Measure a wand waved through the volume with an existing rig; flag drift.

    Prints the wand length error by region of the volume and each camera's reprojection error.
    Exit code 0: the rig is fine; 3: it has drifted (recalibrate); 1: an error.

    \b
    Example:
      irmocap calibrate check recordings/wand2 --rig rig.toml --wand-mm 500
    """
    check_session_folder(session, "the wand wave `irmocap record` wrote")
    if wand_mm <= 0:
        raise click.BadParameter(f"the wand length must be > 0 mm, got {wand_mm}", param_hint="--wand-mm")
    rig = _core.Rig.load(rig_path)
    with frames_progress("detecting") as progress:
        task = progress.add_task("detecting", total=None, rate="")
        detected = progress_callback(progress, task)
        try:
            recording = _core.read_wand_session(session, wand_mm, progress=detected)
        except KeyboardInterrupt:
            recording = None
    if recording is None:
        exit_interrupted(f"while detecting the wand, after {detected.done} frames: the rig is not checked "
                         "(check writes no file)")
    report = _core.check_wand_accuracy(rig, recording, max_rms_error_mm=max_rms_mm)
    t = table(f"wand length by region ({report.overall.frames} frames)", ["Region", "frames", "mean mm", "rms error mm", "max error mm"])
    for r in report.regions:
        s = r.length
        t.add_row(r.name, str(s.frames), f"{s.mean_mm:.3f}" if s.frames else "-",
                  f"{s.rms_error_mm:.3f}" if s.frames else "-", f"{s.max_error_mm:.3f}" if s.frames else "-")
    console.print(t)
    cams = table("cameras", ["Camera", "observations", "rms px"])
    for c in report.cameras:
        cams.add_row(c.name, str(c.observations), f"{c.rms_px:.3f}")
    console.print(cams)
    for reason in report.reasons:
        console.print(f"[yellow]{reason}")
    if report.drifted:
        console.print("[red]the rig has drifted: recalibrate")
        raise SystemExit(EXIT_DRIFTED)
    console.print("the rig is fine")


from .calibrate_refine import refine  # noqa: E402  (its own module: `calibrate refine`, issue 19 item 4)

calibrate.add_command(refine)
