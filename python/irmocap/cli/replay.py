"""``irmocap replay``: run a recorded session through the pipeline and report what it made of it."""

from __future__ import annotations

import time
from pathlib import Path

import click
import numpy as np

from .. import _core
from .common import (check_output_writable, console, exit_interrupted, frames_progress, frames_text,
                     friendly_errors, open_session, realtime_options, rate_text, session_options, table)
from .quality import QualityTally, min_complete_option, require_skeleton_for_min_complete


class ReplayTally:
    """What a replay found, frame by frame, for the summary table."""

    def __init__(self, has_skeleton: bool = False) -> None:
        self.frames = 0
        self.pipeline_ms: list[float] = []
        self.markers: list[int] = []
        self.ghosts: list[int] = []
        self.continued: list[int] = []
        self.quality = QualityTally(has_skeleton)

    def add(self, fc) -> None:
        self.frames += 1
        self.pipeline_ms.append(fc.pipeline_ms)
        status = fc.reconstruction["status"]
        self.markers.append(int(np.sum(status == _core.MARKER_CONFIRMED)))
        self.ghosts.append(int(np.sum(status == _core.MARKER_AMBIGUOUS)))
        self.continued.append(int(np.sum(status == _core.MARKER_PREDICTED)))
        self.quality.add_frame(fc)

    def summary(self, title: str, elapsed_s: float, stats: dict, rig=None, drift: dict | None = None):
        t = table(title, ["Quantity", "value"])
        t.add_row("frames", str(self.frames))
        t.add_row("frames/s (replay)", f"{self.frames / max(elapsed_s, 1e-9):.0f}")
        if self.pipeline_ms:
            t.add_row("pipeline ms per frame: median / p99",
                      f"{np.median(self.pipeline_ms):.3f} / {np.percentile(self.pipeline_ms, 99):.3f}")
            t.add_row("3D markers per frame (mean)", f"{np.mean(self.markers):.1f}")
            t.add_row("ghost candidates per frame (mean)", f"{np.mean(self.ghosts):.2f}")
            t.add_row("continued along one camera's ray per frame (mean)", f"{np.mean(self.continued):.2f}")
        self.quality.add_rows(t)
        t.add_row("frames dropped by the source", str(stats.get("source_dropped", 0)))
        if drift is not None:
            add_drift_rows(t, drift)
        if rig is not None:
            add_mask_rows(t, rig)
        return t


def add_drift_rows(t, drift: dict) -> None:
    """What the drift stage (Session.camera_drift) made of the take: the cameras that moved during it."""
    if drift["pair_only"]:
        if drift["inconsistent"]:
            t.add_row("camera drift", f"the two cameras stopped agreeing at {drift['inconsistent_at_s']:.2f} s: one of "
                      "them moved (with two cameras the moved one cannot be told from the other): calibrate again")
        else:
            t.add_row("camera drift", "none seen (with two cameras only the pair is watched, not each camera)")
        return
    cameras = drift["cameras"]
    moved = [c for c in cameras if c["state"] == "drifted"]
    if drift["inconsistent"]:
        t.add_row("camera drift", f"the cameras stopped agreeing at {drift['inconsistent_at_s']:.2f} s and no one "
                  "camera explains it (more than one moved?): calibrate again")
    for c in moved:
        t.add_row(f"camera drift: {c['name']}", f"moved at {c['drifted_at_s']:.2f} s: markers {c['shift_px']:.2f} px "
                  f"off (RMS {c['baseline_rms_px']:.3f} px at first)")
    if not moved and not drift["inconsistent"]:
        untested = [c["name"] for c in cameras if c["state"] in ("untested", "learning")]
        text = "none: every camera agrees with the others as at the start"
        if untested:
            text += f" (not watched, too few markers seen with two other cameras: {', '.join(untested)})"
        t.add_row("camera drift", text)


def report_moved_cameras(drift: dict | None, session: Path) -> None:
    """A warning per camera that moved during the take, with the command that re-estimates it."""
    if drift is None or drift["pair_only"]:
        return
    for c in drift["cameras"]:
        if c["state"] == "drifted":
            console.print(f"[yellow]Camera {c['name']} moved during the take (at {c['drifted_at_s']:.2f} s): "
                          f"irmocap calibrate refine {session} --rig RIG re-estimates its pose from this take.[/]")


def add_mask_rows(t, rig) -> None:
    """Each camera's mask of static reflections (Camera.mask), or that there is none."""
    masked = [rig[c] for c in range(len(rig)) if len(rig[c].mask)]
    if not masked:
        t.add_row("masks of static reflections", "none (irmocap mask learns them from the empty volume)")
    for camera in masked:
        share = 100.0 * camera.masked_pixels / (camera.model.width * camera.model.height)
        t.add_row(f"mask of {camera.name}", f"{len(camera.mask)} rectangles, {camera.masked_pixels} px ({share:.2f} %)")


@click.command()
@session_options
@click.option("--paced", is_flag=True, help="Deliver frames at the recorded rate instead of as fast as possible.")
@click.option("--speed", default=1.0, show_default=True, type=click.FloatRange(min=0.01, max=100.0),
              help="With --paced: speed factor (2 = twice as fast as recorded).")
@click.option("--frames", "max_frames", type=click.IntRange(min=1), default=None, help="Stop after this many frames.")
@click.option("--rerun", "rerun_path", type=click.Path(path_type=Path), default=None,
              help="Also write a Rerun recording (.rrd) of what the pipeline made of every frame (needs rerun-sdk).")
@click.option("--rerun-images", is_flag=True, help="With --rerun: include every camera image (large files).")
@click.option("--overwrite", is_flag=True, help="Replace the --rerun file if it exists.")
@min_complete_option
@realtime_options
@friendly_errors
def replay(session: Path, models: Path | None, mocap: Path | None, rig: Path | None, actors: tuple, paced: bool,
           speed: float,
           max_frames: int | None, rerun_path: Path | None, rerun_images: bool, overwrite: bool,
           min_complete_pct: float | None, realtime_priority: int | None, lock_memory: bool) -> None:
    """Replay a recorded session: detection, reconstruction, models and skeleton, with a summary.

    SESSION is a folder with session.toml (what `irmocap record` writes), or camera nodes on DDS
    (dds:domain=N?cameras=cam0,cam1 with --rig; `irmocap node`). With --models the rigid models are
    recognized; with --models and --mocap the skeleton is fitted as well. With --actor (repeated) every
    actor's skeleton is fitted, and the summary gives each actor's share of fitted and complete frames.

    With --rerun out.rrd the markers, models, skeleton, blobs and cameras of every frame go into a
    Rerun recording as well (open it with `rerun out.rrd`; install with pip install 'irmocap[rerun]').

    The summary says how often each model was found and the skeleton fitted and complete, and
    warns when that is low. It also names a camera that moved during the take (its markers no longer
    where the other cameras put them; `irmocap calibrate refine` re-estimates it). Ctrl-C ends the
    replay with its summary (and the --rerun recording of the frames done so far), exit code 130.

    \b
    Examples:
      irmocap replay takes/walk --models actor/models.toml --mocap actor/actor.mocap
      irmocap replay takes/walk --models actor/models.toml --mocap actor/actor.mocap --rerun walk.rrd
      irmocap replay takes/duet --actor ann=ann/models.toml,ann/actor.mocap --actor bo=bo/models.toml,bo/actor.mocap
    """
    if rerun_images and rerun_path is None:
        raise click.UsageError("--rerun-images needs --rerun FILE.rrd")
    require_skeleton_for_min_complete(min_complete_pct, mocap or (actors[0][2] if actors else None))
    if rerun_path is not None:
        check_output_writable(rerun_path, overwrite, "--rerun")
    tally = ReplayTally(has_skeleton=mocap is not None or bool(actors))
    interrupted = False
    with open_session(session, models, mocap, rig, actors, paced=paced, speed=speed,
                      realtime_priority=realtime_priority or 0, lock_memory=lock_memory) as s:
        rerun_log = _open_rerun_log(rerun_path, s.rig, rerun_images, overwrite) if rerun_path else None
        total = s.frame_count if max_frames is None else min(max_frames, s.frame_count or max_frames)
        started = time.perf_counter()
        try:
            with frames_progress("replay") as progress:
                task = progress.add_task("replay", total=total, rate="")
                for fc in s:
                    tally.add(fc)
                    if rerun_log is not None:
                        rerun_log.add(fc)
                    progress.update(task, completed=tally.frames, rate=rate_text(tally.frames, started))
                    if max_frames is not None and tally.frames >= max_frames:
                        break
        except KeyboardInterrupt:
            interrupted = True  # the Rerun recording keeps the frames logged so far
        except BaseException:
            if rerun_log is not None:
                rerun_log.discard()  # no half-written recording under the final name
            raise
        if rerun_log is not None:
            rerun_log.close()
        elapsed = time.perf_counter() - started
        stats = s.stats
        session_rig = s.rig
        drift = s.camera_drift
    console.print(tally.summary(f"replay of {session}", elapsed, stats, session_rig, drift))
    report_moved_cameras(drift, session)
    kept = "nothing is written without --rerun"
    if rerun_log is not None:
        console.print(f"Rerun recording of {rerun_log.frames} frames -> {rerun_log.path} (open it with: rerun {rerun_log.path})")
        kept = f"{rerun_log.path} written with {frames_text(rerun_log.frames)}"
    if interrupted:
        tally.quality.report()
        exit_interrupted(f"after {tally.frames} of {total} frames: {kept}" if total else
                         f"after {tally.frames} frames: {kept}")
    tally.quality.report(min_complete_pct, f"{rerun_log.path} is written and kept" if rerun_log is not None else
                         "nothing is written without --rerun")


def _open_rerun_log(path: Path, rig, images: bool, overwrite: bool):
    from ..rerun_log import RerunLog

    try:
        return RerunLog(path, rig, images=images, overwrite=overwrite)
    except ImportError as error:
        raise click.ClickException(str(error)) from None
    except FileExistsError as error:
        raise click.ClickException(f"{error} (--overwrite replaces it)") from None
