"""``irmocap export``: replay a recorded session and write what the engine made of it to files
other software reads (SYSTEM.md §7; issue 5): C3D, TRC, CSM, BVH and the thesis' RAW."""

from __future__ import annotations

import time
import tomllib
from pathlib import Path

import click
import numpy as np

from .. import _core
from .common import (BVH_IMPORT_HINT, check_output_writable, console, exit_interrupted, frames_progress, frames_text,
                     friendly_errors, open_session, rate_text, session_options, table)
from .quality import QualityTally, distinct_poses, min_complete_option, require_skeleton_for_min_complete

FORMATS = {".c3d": "C3D (markers with residuals and camera masks, joints)", ".trc": "TRC (joints)",
           ".csm": "CSM (joints)", ".bvh": "BVH (skeleton with rotations)", ".raw": "RAW (the thesis' joints)"}


def session_fps(session: Path) -> float:
    return float(tomllib.loads((session / "session.toml").read_text()).get("fps", 0.0)) or 100.0


class BvhCollector:
    """Joints and rotations of every frame, written as one BVH at the end (its header holds the offsets).
    `actor`: the skeleton of that actor (a session of several, --actor); None: the session's one."""

    def __init__(self, actor: str | None = None) -> None:
        self.actor = actor
        self.joints: list[np.ndarray] = []
        self.rotations: list[np.ndarray] = []

    def add(self, fc) -> None:
        fit = fc.skeleton_fit if self.actor is None else fc.skeleton_fits.get(self.actor)
        nan = np.full((20, 3), np.nan)
        self.joints.append(fit.skeleton.positions_mm if fit is not None else nan)
        self.rotations.append(fit.rotations if fit is not None else np.full((20, 3, 3), np.nan))


@click.command()
@session_options
@click.option("--out", "outputs", multiple=True, required=True, type=click.Path(path_type=Path),
              help="A file to write; the format follows the extension: " + ", ".join(FORMATS) + ". Repeat for several.")
@click.option("--count", type=click.IntRange(min=1), default=None,
              help="RAW: records to capture (default: every frame, up to the maximum the memory budget holds).")
@click.option("--overwrite", is_flag=True, help="Replace existing files.")
@min_complete_option
@friendly_errors
def export(session: Path, models: Path | None, mocap: Path | None, rig: Path | None, actors: tuple,
           outputs: tuple[Path, ...], count: int | None, overwrite: bool, min_complete_pct: float | None) -> None:
    """Replay SESSION and export the result: each --out file is written once, atomically.

    Skeleton outputs (TRC, CSM, BVH, RAW) need --models and --mocap; C3D needs --models (its model
    markers carry residuals and camera masks; joints are added with --mocap).

    With --actor (repeated, several actors) each --out X.bvh or X.raw is written once per actor, as
    X_NAME.bvh (X_NAME.raw) with that actor's skeleton, and a C3D, TRC or CSM holds every actor
    (joints "NAME:joint" as Vicon names a subject's; a C3D's markers "NAME:model:marker").

    The summary says how often each model was found and the skeleton fitted and complete, and
    warns when that is low (another actor's models, markers the cameras do not see). Frames
    without a fit repeat the last fitted skeleton. Ctrl-C writes every file with the frames done
    so far (exit code 130).

    The BVH is in centimetres at the session's frame rate: in Blender, import it with Scale 0.01
    and 'Update Scene FPS' (Python: bpy.ops.import_anim.bvh(global_scale=0.01,
    update_scene_fps=True)); the defaults make a 100 times too tall actor at 24 frames/s.

    \b
    Example:
      irmocap export takes/walk --models models.toml --mocap actor.mocap --out walk.c3d --out walk.bvh
      irmocap export takes/duet --actor ann=ann.toml,ann.mocap --actor bo=bo.toml,bo.mocap --out duet.bvh
    """
    for out in outputs:
        if out.suffix.lower() not in FORMATS:
            raise click.BadParameter(f"{out}: unknown format '{out.suffix}'; use one of {', '.join(FORMATS)}",
                                     param_hint="--out")
        if out.suffix.lower() != ".c3d" and mocap is None and not actors:
            raise click.UsageError(f"{out} holds the skeleton: give --models and --mocap")
        if out.suffix.lower() == ".c3d" and models is None and not actors:
            raise click.UsageError(f"{out}: C3D export needs --models (the labelled markers come from the models)")
    require_skeleton_for_min_complete(min_complete_pct, mocap or (actors[0][2] if actors else None))
    actor_of: dict[Path, str | None] = {out: None for out in outputs}
    if actors:  # X.bvh -> X_NAME.bvh (and RAW) per actor; a C3D, TRC or CSM holds every actor
        actor_of = {}
        for out in outputs:
            if out.suffix.lower() in (".bvh", ".raw"):
                actor_of.update({out.with_name(f"{out.stem}_{name}{out.suffix}"): name for name, _, _ in actors})
            else:
                actor_of[out] = None
        outputs = tuple(actor_of)
    if len({out.resolve() for out in outputs}) != len(outputs):
        raise click.BadParameter("the same file is given twice", param_hint="--out")
    for out in outputs:
        check_output_writable(out, overwrite)
    fps = session_fps(session) if (session / "session.toml").is_file() else 100.0
    with open_session(session, models, mocap, rig, actors) as s:
        frames = s.frame_count or 0
        modules, finishers, bvh, raw = [], [], [], None
        collected: list[BvhCollector] = []  # the actors' joints for a TRC, CSM or RAW
        for out in outputs:
            kind = out.suffix.lower()
            if kind == ".c3d":
                module = _core.C3dExport(out, rate_hz=fps, overwrite=overwrite)
                modules.append(module)
                finishers.append((out, module.finish, lambda m=module: m.status["frames"]))
            elif kind in (".trc", ".csm", ".raw") and actors:
                # Every actor's joints (TRC, CSM) or one actor's (RAW), written at the end.
                names = [actor_of[out]] if kind == ".raw" else [name for name, _, _ in actors]
                collectors = [BvhCollector(name) for name in names]
                collected.extend(collectors)
                finishers.append((out, lambda o=out, n=names, c=collectors: _write_actors(o, n, c, fps, overwrite),
                                  lambda c=collectors: len(c[0].joints)))
            elif kind in (".trc", ".csm"):
                module = _core.TrajectoryExport(out, kind[1:], rate_hz=fps, overwrite=overwrite)
                modules.append(module)
                finishers.append((out, module.finish, lambda m=module: m.status["frames_written"]))
            elif kind == ".bvh":
                collector = BvhCollector(actor_of[out])
                bvh.append((out, collector))
                finishers.append((out, lambda o=out, c=collector: _core.write_bvh(
                    o, np.stack(c.joints), np.stack(c.rotations), fps, overwrite=overwrite),
                    lambda c=collector: len(c.joints)))
            elif kind == ".raw":
                raw = _core.RawCapture()
                records = min(count or frames or raw.capacity, raw.capacity)
                if count is not None and count > raw.capacity:
                    raise click.BadParameter(f"{count} records do not fit the memory budget; at most {raw.capacity}",
                                             param_hint="--count")
                modules.append(raw)
                raw.start(out, records, rate_hz=fps, overwrite=overwrite)
                finishers.append((out, lambda r=raw: _finish_raw(r), lambda r=raw: r.status["captured"]))
        for module in modules:
            s.add_module(module)
        tally = QualityTally(has_skeleton=mocap is not None or bool(actors))
        done, started, interrupted = 0, time.perf_counter(), False
        try:
            with frames_progress("export") as progress:
                task = progress.add_task("export", total=frames or None, rate="")
                for fc in s:
                    for _, collector in bvh:
                        collector.add(fc)
                    for collector in collected:
                        collector.add(fc)
                    tally.add_frame(fc)
                    done += 1
                    progress.update(task, completed=done, rate=rate_text(done, started))
        except KeyboardInterrupt:
            interrupted = True  # every file is finished with the frames done so far
    summary = table(f"export of {session} ({done} frames)", ["File", "format", "frames"])
    written = []
    for out, finish, frames_written in finishers:
        if (out.suffix.lower() == ".bvh" or (actors and out.suffix.lower() != ".c3d")) and done == 0:
            summary.add_row(str(out), FORMATS[out.suffix.lower()].split(" ")[0], "not written (no frames)")
            continue
        finish()
        written.append(f"{out.name} written with {frames_text(frames_written())}")
        summary.add_row(str(out), FORMATS[out.suffix.lower()].split(" ")[0], str(frames_written()))
    console.print(summary)
    if any(out.suffix.lower() == ".bvh" for out in outputs):
        console.print(BVH_IMPORT_HINT)
    quality = table("quality", ["Quantity", "value"])
    tally.add_rows(quality)
    if quality.row_count:
        console.print(quality)
    poses = {out.name: distinct_poses(np.stack(c.joints), np.stack(c.rotations)) for out, c in bvh if c.joints}
    kept = ", ".join(written) or "no file written"
    if interrupted:
        tally.report(bvh_poses=poses)
        exit_interrupted(f"after {done} of {frames} frames: {kept}" if frames else f"after {done} frames: {kept}")
    tally.report(min_complete_pct, ("the files are written and kept: " + ", ".join(str(o) for o, *_ in finishers)),
                 poses)


def _write_actors(out: Path, names: list[str], collectors: list[BvhCollector], fps: float, overwrite: bool) -> None:
    """A TRC or CSM of every actor's joints ("NAME:joint"), or one actor's RAW."""
    if out.suffix.lower() == ".raw":
        _core.write_raw(out, np.stack(collectors[0].joints), fps, overwrite=overwrite)
        return
    labels = [f"{name}:{joint}" for name in names for joint in _core.JOINT_NAMES]
    points = np.concatenate([np.stack(c.joints) for c in collectors], axis=1)
    writer = _core.write_trc if out.suffix.lower() == ".trc" else _core.write_csm
    writer(out, labels, points, fps, overwrite=overwrite)


def _finish_raw(capture) -> None:
    capture.stop()
    if not capture.wait(60.0):
        raise click.ClickException("the RAW file was still being written after 60 s")
    status = capture.status
    if status.get("error"):
        raise click.ClickException(status["error"])
