"""``irmocap label``: offline labelling of an existing recording — unlabeled 3D markers from a C3D
or TRC file in, the actor's models and 20-joint skeleton out (SYSTEM.md §5 on recorded data)."""

from __future__ import annotations

import time
from pathlib import Path

import click
import numpy as np

from .. import _core
from .common import (BVH_IMPORT_HINT, check_output_writable, console, exit_interrupted, frames_progress, frames_text,
                     friendly_errors, rate_text, table)
from .quality import QualityTally, distinct_poses, min_complete_option

READERS = {".c3d": _core.read_c3d, ".trc": _core.read_trc}
WRITERS = (".c3d", ".trc", ".csm", ".bvh", ".raw")


class FitChunks:
    """Sizes of the chunks a trial is fitted in: the fitter keeps its history across chunks (the
    result does not depend on them), and short calls let the progress bar move and Ctrl-C be
    answered at once. A trial costs from 50000 frames/s (the right actor) to 12 (another actor
    among 190 markers), so the size follows the measured rate: each call should last about
    `target_s`, starting with one frame and at most doubling from one call to the next."""

    def __init__(self, target_s: float = 0.1, most_frames: int = 20000) -> None:
        self.target_s = target_s
        self.most_frames = most_frames
        self.size = 1

    def took(self, frames: int, seconds: float) -> None:
        """The last call fitted `frames` in `seconds`: size the next one."""
        per_target = int(self.target_s * frames / max(seconds, 1e-9))
        self.size = max(1, min(per_target, 2 * max(frames, 1), self.most_frames))


def write_skeleton(out: Path, joints: np.ndarray, rotations: np.ndarray, rate_hz: float, overwrite: bool) -> None:
    kind = out.suffix.lower()
    labels = list(_core.JOINT_NAMES)
    if kind == ".c3d":
        _core.write_c3d(out, labels, joints, rate_hz, overwrite=overwrite)
    elif kind == ".trc":
        _core.write_trc(out, labels, joints, rate_hz, overwrite=overwrite)
    elif kind == ".csm":
        _core.write_csm(out, labels, joints, rate_hz, overwrite=overwrite)
    elif kind == ".bvh":
        _core.write_bvh(out, joints, rotations, rate_hz, overwrite=overwrite)
    else:
        _core.write_raw(out, joints, rate_hz, overwrite=overwrite)


def physical_markers(trial: Path, data: dict) -> tuple[np.ndarray, dict[str, int]]:
    """The trial's markers (F, M, 3) without the model outputs a lab file stores as points beside
    them (Plug-in-Gait's angles, forces, moments, powers, segment points, centre of mass: the
    reader's point_kinds), and how many of each kind were left out."""
    kinds = list(data["point_kinds"])
    is_marker = np.array([kind == "marker" for kind in kinds], dtype=bool)
    outputs: dict[str, int] = {}
    for kind in kinds:
        if kind != "marker":
            outputs[kind] = outputs.get(kind, 0) + 1
    if not is_marker.any():
        raise click.ClickException(f"{trial} holds no markers: its {len(kinds)} points are all model outputs "
                                   f"({outputs_text(outputs)})")
    return np.asarray(data["positions_mm"], dtype=float)[:, is_marker], outputs


def outputs_text(outputs: dict[str, int]) -> str:
    """"158 (76 segment, 26 angle, ...)": how many model outputs, of which kinds."""
    by_count = sorted(outputs.items(), key=lambda item: (-item[1], item[0]))
    return f"{sum(outputs.values())} (" + ", ".join(f"{n} {kind}" for kind, n in by_count) + ")"


@click.command()
@click.argument("trial", type=click.Path(path_type=Path))
@click.option("--models", required=True, type=click.Path(path_type=Path), help="models.toml of the actor's rigid models.")
@click.option("--mocap", required=True, type=click.Path(path_type=Path), help="The actor's .mocap configuration.")
@click.option("--out", required=True, type=click.Path(path_type=Path),
              help="The labelled skeleton: " + ", ".join(WRITERS) + " (by extension).")
@click.option("--overwrite", is_flag=True, help="Replace an existing --out file.")
@min_complete_option
@friendly_errors
def label(trial: Path, models: Path, mocap: Path, out: Path, overwrite: bool, min_complete_pct: float | None) -> None:
    """Label TRIAL (a C3D or TRC file of unlabeled 3D markers, any order, gaps allowed): find the
    actor's models and fit the skeleton in every frame, then write the joints to --out.

    The summary says how often each model was found and the skeleton fitted and complete, and
    warns when that is low (another actor's models). Ctrl-C writes --out with the frames fitted
    so far (exit code 130).

    \b
    Example:
      irmocap label session01.c3d --models models.toml --mocap actor.mocap --out session01.bvh
    """
    reader = READERS.get(trial.suffix.lower())
    if reader is None:
        raise click.BadParameter(f"{trial}: not a C3D or TRC file (by its extension)", param_hint="TRIAL")
    if out.suffix.lower() not in WRITERS:
        raise click.BadParameter(f"{out}: unknown format '{out.suffix}'; use one of {', '.join(WRITERS)}",
                                 param_hint="--out")
    for path, what in ((trial, "TRIAL"), (models, "--models"), (mocap, "--mocap")):
        if not path.is_file():
            raise click.ClickException(f"{what} {path} does not exist")
    check_output_writable(out, overwrite)
    data = reader(trial)
    points, outputs = physical_markers(trial, data)
    rate_hz = float(data["rate_hz"]) or 100.0
    model_list = _core.load_models(models)
    fitter = _core.SkeletonFitter(model_list, _core.MocapConfig.load(mocap))
    if not len(points):
        raise click.ClickException(f"{trial} holds no frames")
    parts, interrupted, chunks = [], False, FitChunks()
    try:
        with frames_progress("label") as progress:
            task = progress.add_task("label", total=len(points), rate="")
            started, done = time.perf_counter(), 0
            while done < len(points):
                call_started = time.perf_counter()
                parts.append(fitter.fit_trial(points[done:done + chunks.size]))
                fitted = len(parts[-1]["status"])
                chunks.took(fitted, time.perf_counter() - call_started)
                done += fitted
                progress.update(task, completed=done, rate=rate_text(done, started))
    except KeyboardInterrupt:
        interrupted = True  # --out gets the frames fitted so far
    done = sum(len(p["status"]) for p in parts)
    if interrupted and not done:
        exit_interrupted(f"after 0 of {len(points)} frames: {out} not written")
    fit = {key: np.concatenate([p[key] for p in parts]) for key in parts[0]}
    write_skeleton(out, fit["joints_mm"], fit["rotations"], rate_hz, overwrite)
    tally = QualityTally(has_skeleton=True)
    tally.add_trial(fit, [model.name for model in model_list])
    summary = table(f"{trial.name} -> {out.name}", ["Quantity", "value"])
    summary.add_row("frames", str(done) if not interrupted else f"{done} of {len(points)}")
    summary.add_row("markers per frame (max)", str(int(np.isfinite(points[..., 0]).sum(axis=1).max(initial=0))))
    summary.add_row("model outputs left out", str(sum(outputs.values())))
    tally.add_rows(summary)
    joints_known = np.all(np.isfinite(fit["joints_mm"]), axis=2)
    summary.add_row("joints known (mean of 20)", f"{joints_known.sum(axis=1).mean():.1f}")
    console.print(summary)
    if outputs:
        console.print(f"left out {outputs_text(outputs)} model outputs the trial stores as points (not markers)")
    if out.suffix.lower() == ".bvh":
        console.print(BVH_IMPORT_HINT)
    poses = {out.name: distinct_poses(fit["joints_mm"], fit["rotations"])} if out.suffix.lower() == ".bvh" else None
    if interrupted:
        tally.report(bvh_poses=poses)
        exit_interrupted(f"after {done} of {len(points)} frames: {out} written with {frames_text(done)}")
    tally.report(min_complete_pct, f"{out} is written and kept", poses)
