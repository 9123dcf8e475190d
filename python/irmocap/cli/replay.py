"""``irmocap replay``: run a recorded session through the pipeline and report what it made of it."""

from __future__ import annotations

import time
from pathlib import Path

import click
import numpy as np

from .. import _core
from .common import console, frames_progress, friendly_errors, open_session, rate_text, session_options, table


class ReplayTally:
    """What a replay found, frame by frame, for the summary table."""

    def __init__(self) -> None:
        self.frames = 0
        self.pipeline_ms: list[float] = []
        self.markers: list[int] = []
        self.ghosts: list[int] = []
        self.continued: list[int] = []
        self.model_found: dict[str, int] = {}
        self.skeleton_complete = 0
        self.has_skeleton = False

    def add(self, fc) -> None:
        self.frames += 1
        self.pipeline_ms.append(fc.pipeline_ms)
        status = fc.reconstruction["status"]
        self.markers.append(int(np.sum(status == _core.MARKER_CONFIRMED)))
        self.ghosts.append(int(np.sum(status == _core.MARKER_AMBIGUOUS)))
        self.continued.append(int(np.sum(status == _core.MARKER_PREDICTED)))
        for name, match in fc.models.items():
            self.model_found[name] = self.model_found.get(name, 0) + int(match.found)
        skeleton = fc.skeleton
        if skeleton is not None:
            self.has_skeleton = True
            self.skeleton_complete += int(skeleton.is_complete)

    def summary(self, title: str, elapsed_s: float, stats: dict, rig=None):
        t = table(title, ["Quantity", "value"])
        t.add_row("frames", str(self.frames))
        t.add_row("frames/s (replay)", f"{self.frames / max(elapsed_s, 1e-9):.0f}")
        if self.pipeline_ms:
            t.add_row("pipeline ms per frame: median / p99",
                      f"{np.median(self.pipeline_ms):.3f} / {np.percentile(self.pipeline_ms, 99):.3f}")
            t.add_row("3D markers per frame (mean)", f"{np.mean(self.markers):.1f}")
            t.add_row("ghost candidates per frame (mean)", f"{np.mean(self.ghosts):.2f}")
            t.add_row("continued along one camera's ray per frame (mean)", f"{np.mean(self.continued):.2f}")
        for name, found in self.model_found.items():
            t.add_row(f"model {name} found", f"{100.0 * found / max(self.frames, 1):.1f} %")
        if self.has_skeleton:
            t.add_row("skeleton complete", f"{100.0 * self.skeleton_complete / max(self.frames, 1):.1f} %")
        t.add_row("frames dropped by the source", str(stats.get("source_dropped", 0)))
        if rig is not None:
            add_mask_rows(t, rig)
        return t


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
@friendly_errors
def replay(session: Path, models: Path | None, mocap: Path | None, rig: Path | None, paced: bool, speed: float,
           max_frames: int | None, rerun_path: Path | None, rerun_images: bool, overwrite: bool) -> None:
    """Replay a recorded session: detection, reconstruction, models and skeleton, with a summary.

    SESSION is a folder with session.toml (what `irmocap record` writes). With --models the rigid
    models are recognized; with --models and --mocap the skeleton is fitted as well.

    With --rerun out.rrd the markers, models, skeleton, blobs and cameras of every frame go into a
    Rerun recording as well (open it with `rerun out.rrd`; install with pip install 'irmocap[rerun]').

    \b
    Examples:
      irmocap replay takes/walk --models actor/models.toml --mocap actor/actor.mocap
      irmocap replay takes/walk --models actor/models.toml --mocap actor/actor.mocap --rerun walk.rrd
    """
    if rerun_images and rerun_path is None:
        raise click.UsageError("--rerun-images needs --rerun FILE.rrd")
    tally = ReplayTally()
    with open_session(session, models, mocap, rig, paced=paced, speed=speed) as s:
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
        except BaseException:
            if rerun_log is not None:
                rerun_log.discard()  # no half-written recording under the final name
            raise
        if rerun_log is not None:
            rerun_log.close()
        elapsed = time.perf_counter() - started
        stats = s.stats
        session_rig = s.rig
    console.print(tally.summary(f"replay of {session}", elapsed, stats, session_rig))
    if rerun_log is not None:
        console.print(f"Rerun recording of {rerun_log.frames} frames -> {rerun_log.path} (open it with: rerun {rerun_log.path})")


def _open_rerun_log(path: Path, rig, images: bool, overwrite: bool):
    from ..rerun_log import RerunLog

    try:
        return RerunLog(path, rig, images=images, overwrite=overwrite)
    except ImportError as error:
        raise click.ClickException(str(error)) from None
    except FileExistsError as error:
        raise click.ClickException(f"{error} (--overwrite replaces it)") from None
