"""``irmocap label``: offline labelling of an existing recording — unlabeled 3D markers from a C3D
or TRC file in, the actor's models and 20-joint skeleton out (SYSTEM.md §5 on recorded data)."""

from __future__ import annotations

import time
from pathlib import Path

import click
import numpy as np

from .. import _core
from ..prop_tracking import Prop, PropTracks, teach_props, track_point_props, track_rigid_props
from ..trial_subjects import TrialOwners, known_marker_labels, split_subjects
from .common import (BVH_IMPORT_HINT, check_output_writable, console, exit_interrupted, frames_progress, frames_text,
                     friendly_errors, parse_actor_options, rate_text, table)
from .quality import QualityTally, distinct_poses, joints_never_given, min_complete_option, model_hints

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


def write_labelled(out: Path, joints: np.ndarray, rotations: np.ndarray, rate_hz: float, overwrite: bool,
                   actor: str, props: list[Prop], tracks: PropTracks) -> None:
    """The skeleton's joints and, in the formats that take labelled points (C3D, TRC, CSM), every
    prop's markers. With props every label names its owner as Vicon writes it ("Subject 8:l_hip",
    "Stick:Stick 1"); a rigid prop's hidden markers are where its found pose puts them."""
    kind = out.suffix.lower()
    if kind == ".bvh":
        _core.write_bvh(out, joints, rotations, rate_hz, overwrite=overwrite)
        return
    if kind == ".raw":
        _core.write_raw(out, joints, rate_hz, overwrite=overwrite)
        return
    labels, positions = list(_core.JOINT_NAMES), [joints]
    if props:
        labels = [f"{actor}:{joint}" if actor else joint for joint in labels]
        for prop in props:
            labels += [f"{prop.name}:{name}" for name in prop.marker_names]
            positions.append(tracks.positions_mm[prop.name][:len(joints)])
    points = np.concatenate(positions, axis=1)
    writer = {".c3d": _core.write_c3d, ".trc": _core.write_trc, ".csm": _core.write_csm}[kind]
    writer(out, labels, points, rate_hz, overwrite=overwrite)


def write_labelled_actors(out: Path, fits: dict[str, dict], rate_hz: float, overwrite: bool, props: list[Prop],
                          tracks: PropTracks) -> list[Path]:
    """Several actors (--actor): a C3D, TRC or CSM holds every actor's joints as "NAME:joint" (Vicon's
    subject prefixes) and the props' markers; a BVH or RAW holds one skeleton, so X.bvh is written
    as X_NAME.bvh per actor. Returns the files written."""
    kind = out.suffix.lower()
    if kind in (".bvh", ".raw"):
        written = []
        for name, fit in fits.items():
            path = actor_output(out, name)
            write_labelled(path, fit["joints_mm"], fit["rotations"], rate_hz, overwrite, "", [], tracks)
            written.append(path)
        return written
    labels, positions = [], []
    for name, fit in fits.items():
        labels += [f"{name}:{joint}" for joint in _core.JOINT_NAMES]
        positions.append(fit["joints_mm"])
    frames = len(positions[0])
    for prop in props:
        labels += [f"{prop.name}:{marker}" for marker in prop.marker_names]
        positions.append(tracks.positions_mm[prop.name][:frames])
    writer = {".c3d": _core.write_c3d, ".trc": _core.write_trc, ".csm": _core.write_csm}[kind]
    writer(out, labels, np.concatenate(positions, axis=1), rate_hz, overwrite=overwrite)
    return [out]


def actor_output(out: Path, actor: str) -> Path:
    """X.bvh -> X_NAME.bvh: one skeleton file per actor (as `irmocap export --actor`)."""
    return out.with_name(f"{out.stem}_{actor}{out.suffix}")


def fit_actors(fitter, fed: np.ndarray, model_names: dict[str, list[str]]) -> tuple[dict[str, dict], bool]:
    """Every actor's skeleton in every frame of `fed` (F, N, 3) with a MultiActorFitter: per actor
    the arrays SkeletonFitter.fit_trial gives, and whether Ctrl-C cut the run short (the frames
    fitted so far are kept)."""
    names = list(model_names)
    frames = len(fed)
    out = {name: {"joints_mm": np.full((frames, 20, 3), np.nan), "rotations": np.full((frames, 20, 3, 3), np.nan),
                  "status": np.ones(frames, dtype=np.uint8), "point_of_joint": np.full((frames, 20), -1, np.int32),
                  "models_found": np.zeros((frames, len(model_names[name])), dtype=bool)} for name in names}
    done, interrupted = 0, False
    try:
        with frames_progress("label") as progress:
            task = progress.add_task("label", total=frames, rate="")
            started = time.perf_counter()
            for f in range(frames):
                fits = fitter.fit(fed[f], f)
                for name in names:
                    fit, record = fits[name], out[name]
                    record["joints_mm"][f] = fit.skeleton.positions_mm
                    record["rotations"][f] = fit.rotations
                    record["status"][f] = 0 if fit.fitted else 1
                    record["point_of_joint"][f] = fit.point_of_joint
                    found = fitter.matches(name)
                    record["models_found"][f] = [found[m].found for m in model_names[name]]
                done = f + 1
                if done % 50 == 0 or done == frames:
                    progress.update(task, completed=done, rate=rate_text(done, started))
    except KeyboardInterrupt:
        interrupted = True
    return {name: {key: value[:done] for key, value in record.items()} for name, record in out.items()}, interrupted


def physical_markers(trial: Path, data: dict) -> tuple[np.ndarray, list[str], dict[str, int]]:
    """The trial's markers (F, M, 3) and their labels, without the model outputs a lab file stores
    as points beside them (Plug-in-Gait's angles, forces, moments, powers, segment points, centre of
    mass: the reader's point_kinds), and how many of each kind were left out."""
    kinds = list(data["point_kinds"])
    is_marker = np.array([kind == "marker" for kind in kinds], dtype=bool)
    outputs: dict[str, int] = {}
    for kind in kinds:
        if kind != "marker":
            outputs[kind] = outputs.get(kind, 0) + 1
    if not is_marker.any():
        raise click.ClickException(f"{trial} holds no markers: its {len(kinds)} points are all model outputs "
                                   f"({outputs_text(outputs)})")
    labels = [label for label, marker in zip(data["labels"], is_marker) if marker]
    return np.asarray(data["positions_mm"], dtype=float)[:, is_marker], labels, outputs


def outputs_text(outputs: dict[str, int]) -> str:
    """"158 (76 segment, 26 angle, ...)": how many model outputs, of which kinds."""
    by_count = sorted(outputs.items(), key=lambda item: (-item[1], item[0]))
    return f"{sum(outputs.values())} (" + ", ".join(f"{n} {kind}" for kind, n in by_count) + ")"


def props_text(props: list[Prop]) -> str:
    """"Stick (rigid, 6 markers), Puck (1 marker)"."""
    def one(prop: Prop) -> str:
        count = len(prop.columns)
        markers = f"{count} marker" + ("s" if count != 1 else "")
        return f"{prop.name} (rigid, {markers})" if prop.model is not None else f"{prop.name} ({markers})"
    return ", ".join(one(p) for p in props) if props else "none"


def find_props(points: np.ndarray, labels: list[str], subjects: list[dict],
               actor_models: list) -> tuple[TrialOwners, list[Prop], PropTracks]:
    """The trial's subject and props by its labels (trial_subjects), the props taught from its
    frames and the rigid ones found in every frame; warns when a prop looks like one of the
    actor's models (the recognizer could take one for the other)."""
    owners = split_subjects(labels, ["marker"] * len(labels), subjects, known_marker_labels())
    props = teach_props(points, owners)
    models = [p.model for p in props if p.model is not None]
    for model in models:
        for problem in _core.check_distinct(model, actor_models + [m for m in models if m is not model]):
            console.print(f"[yellow]warning: prop {problem}", soft_wrap=True)
    return owners, props, track_rigid_props(points, props)


@click.command()
@click.argument("trial", type=click.Path(path_type=Path))
@click.option("--models", type=click.Path(path_type=Path), help="models.toml of the actor's rigid models.")
@click.option("--mocap", type=click.Path(path_type=Path), help="The actor's .mocap configuration.")
@click.option("--actor", "actors", multiple=True, metavar="NAME=MODELS,MOCAP", callback=parse_actor_options,
              help="One of several actors in the trial: NAME=models.toml,actor.mocap (repeat for each; instead of "
                   "--models and --mocap). Every actor's skeleton is fitted, a marker one actor took is never "
                   "another's, and each output joint is named NAME:joint.")
@click.option("--out", required=True, type=click.Path(path_type=Path),
              help="The labelled skeleton: " + ", ".join(WRITERS) + " (by extension).")
@click.option("--overwrite", is_flag=True, help="Replace an existing --out file.")
@min_complete_option
@friendly_errors
def label(trial: Path, models: Path | None, mocap: Path | None, actors: tuple, out: Path, overwrite: bool,
          min_complete_pct: float | None) -> None:
    """Label TRIAL (a C3D or TRC file of unlabeled 3D markers, any order, gaps allowed): find the
    actor's models and fit the skeleton in every frame, then write the joints to --out.

    Only physical markers are fed: the model outputs a lab file stores as points (Plug-in-Gait's
    angles, forces, segment points, ...) are left out. The props the file names (its SUBJECTS and
    label prefixes, e.g. a stick and a puck) are taught from its first frame that shows them, found
    in every frame beside the actor and written with owner-prefixed labels ("Stick:Stick 1") to a
    C3D, TRC or CSM --out.

    With --actor (repeated) the trial holds several people: each actor's skeleton is fitted to the
    markers no other actor took, and --out names each joint by its actor as Vicon names a subject's
    markers ("Anna:l_knee"); a BVH or RAW --out X.bvh is written as X_NAME.bvh per actor.

    The summary says how often each model was found and the skeleton fitted and complete, and
    warns when that is low (another actor's models). Ctrl-C writes --out with the frames fitted
    so far (exit code 130).

    \b
    Example:
      irmocap label session01.c3d --models models.toml --mocap actor.mocap --out session01.bvh
      irmocap label duet.c3d --actor Anna=anna/models.toml,anna/anna.mocap --actor Bo=bo/models.toml,bo/bo.mocap --out duet.c3d
    """
    reader = READERS.get(trial.suffix.lower())
    if reader is None:
        raise click.BadParameter(f"{trial}: not a C3D or TRC file (by its extension)", param_hint="TRIAL")
    if out.suffix.lower() not in WRITERS:
        raise click.BadParameter(f"{out}: unknown format '{out.suffix}'; use one of {', '.join(WRITERS)}",
                                 param_hint="--out")
    if actors and (models is not None or mocap is not None):
        raise click.UsageError("give either --actor (each actor's models and .mocap) or --models and --mocap, not both")
    if not actors and (models is None or mocap is None):
        raise click.UsageError("give the actor: --models and --mocap (or --actor NAME=models.toml,actor.mocap for each "
                               "of several)")
    if not trial.is_file():
        raise click.ClickException(f"TRIAL {trial} does not exist")
    if actors:
        return label_actors(trial, reader, actors, out, overwrite, min_complete_pct)
    for path, what in ((models, "--models"), (mocap, "--mocap")):
        if not path.is_file():
            raise click.ClickException(f"{what} {path} does not exist")
    check_output_writable(out, overwrite)
    data = reader(trial)
    points, labels, outputs = physical_markers(trial, data)
    rate_hz = float(data["rate_hz"]) or 100.0
    model_list = _core.load_models(models)
    config = _core.MocapConfig.load(mocap)
    fitter = _core.SkeletonFitter(model_list, config)
    if not len(points):
        raise click.ClickException(f"{trial} holds no frames")
    owners, props, tracks = find_props(points, labels, list(data.get("subjects", [])), list(model_list))
    # A point a prop took is not offered to the actor; the actor gets every other physical marker.
    fed = np.where(tracks.taken[..., None], np.nan, points)
    parts, interrupted, chunks = [], False, FitChunks()
    try:
        with frames_progress("label") as progress:
            task = progress.add_task("label", total=len(fed), rate="")
            started, done = time.perf_counter(), 0
            while done < len(fed):
                call_started = time.perf_counter()
                parts.append(fitter.fit_trial(fed[done:done + chunks.size]))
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
    # Single-marker props last: a point the actor made a joint of, or a rigid prop took, is not theirs.
    free = np.all(np.isfinite(fed[:done]), axis=2)
    for f, joint_points in enumerate(fit["point_of_joint"]):
        free[f, joint_points[joint_points >= 0]] = False
    starts = {p.name: points[p.taught_frame, p.columns] for p in props if p.model is None and p.taught_frame >= 0}
    track_point_props(points[:done], props, tracks, free, starts)
    actor = owners.actor or mocap.stem  # the file names no subject: the .mocap names the actor
    write_labelled(out, fit["joints_mm"], fit["rotations"], rate_hz, overwrite, actor, props, tracks)
    tally = QualityTally(has_skeleton=True, without=joints_never_given(config))
    tally.model_hints = model_hints(model_list, config)
    tally.add_trial(fit, [model.name for model in model_list])
    summary = table(f"{trial.name} -> {out.name}", ["Quantity", "value"])
    summary.add_row("frames", str(done) if not interrupted else f"{done} of {len(points)}")
    summary.add_row("points in the trial", str(len(data["labels"])))
    summary.add_row("model outputs left out", str(sum(outputs.values())))
    summary.add_row(f"subject {actor}: markers", str(len(owners.actor_columns)))
    summary.add_row("props", props_text(props))
    summary.add_row("markers fed per frame (max)", str(int(np.isfinite(fed[..., 0]).sum(axis=1).max(initial=0))))
    tally.add_rows(summary)
    joints_known = np.all(np.isfinite(fit["joints_mm"]), axis=2)
    summary.add_row("joints known (mean of 20)", f"{joints_known.sum(axis=1).mean():.1f}")
    for prop in props:
        summary.add_row(f"prop {prop.name} found", f"{100.0 * tracks.found[prop.name][:done].mean():.1f} %")
    console.print(summary)
    if outputs:
        console.print(f"left out {outputs_text(outputs)} model outputs the trial stores as points (not markers)")
    if owners.other_people:
        console.print(f"[yellow]warning: the trial names further persons ({', '.join(owners.other_people)}): "
                      f"their markers were fed to {actor}'s skeleton too (fit every person with --actor "
                      "NAME=models.toml,actor.mocap for each)", soft_wrap=True)
    if props and out.suffix.lower() in (".bvh", ".raw"):
        console.print(f"the props are not in {out.name} (a skeleton format): write .c3d, .trc or .csm to have them")
    if out.suffix.lower() == ".bvh":
        console.print(BVH_IMPORT_HINT)
    poses = {out.name: distinct_poses(fit["joints_mm"], fit["rotations"])} if out.suffix.lower() == ".bvh" else None
    if interrupted:
        tally.report(bvh_poses=poses)
        exit_interrupted(f"after {done} of {len(points)} frames: {out} written with {frames_text(done)}")
    tally.report(min_complete_pct, f"{out} is written and kept", poses)


def label_actors(trial: Path, reader, actors: tuple, out: Path, overwrite: bool,
                 min_complete_pct: float | None) -> None:
    """``label --actor ...``: several actors in one trial (a MultiActorFitter over its frames)."""
    for name, models, mocap in actors:
        for path, what in ((models, "models"), (mocap, ".mocap")):
            if not path.is_file():
                raise click.ClickException(f"--actor {name}: its {what} {path} does not exist")
    per_actor = out.suffix.lower() in (".bvh", ".raw")
    for path in ([actor_output(out, name) for name, _, _ in actors] if per_actor else [out]):
        check_output_writable(path, overwrite)
    loaded = {name: (list(_core.load_models(models)), _core.MocapConfig.load(mocap)) for name, models, mocap in actors}
    fitter = _core.MultiActorFitter(actors=loaded)
    for problem in fitter.problems:
        console.print(f"[yellow]warning: {problem}", soft_wrap=True)
    data = reader(trial)
    points, labels, outputs = physical_markers(trial, data)
    rate_hz = float(data["rate_hz"]) or 100.0
    if not len(points):
        raise click.ClickException(f"{trial} holds no frames")
    every_model = [model for models, _ in loaded.values() for model in models]
    owners, props, tracks = find_props(points, labels, list(data.get("subjects", [])), every_model)
    fed = np.where(tracks.taken[..., None], np.nan, points)  # a point a prop took is no actor's
    model_names = {name: [model.name for model in models] for name, (models, _) in loaded.items()}
    fits, interrupted = fit_actors(fitter, fed, model_names)
    done = len(next(iter(fits.values()))["status"])
    if interrupted and not done:
        exit_interrupted(f"after 0 of {len(points)} frames: {out} not written")
    free = np.all(np.isfinite(fed[:done]), axis=2)
    for fit in fits.values():
        for f, joint_points in enumerate(fit["point_of_joint"]):
            free[f, joint_points[joint_points >= 0]] = False
    starts = {p.name: points[p.taught_frame, p.columns] for p in props if p.model is None and p.taught_frame >= 0}
    track_point_props(points[:done], props, tracks, free, starts)
    written = write_labelled_actors(out, fits, rate_hz, overwrite, props, tracks)
    tally = QualityTally(has_skeleton=True, without=tuple(sorted(set().union(
        *(joints_never_given(config) for _, config in loaded.values())))))
    for name, fit in fits.items():
        tally.add_actor_trial(name, fit, [f"{name}:{m}" for m in model_names[name]])
    summary = table(f"{trial.name} -> {', '.join(p.name for p in written)}", ["Quantity", "value"])
    summary.add_row("frames", str(done) if not interrupted else f"{done} of {len(points)}")
    summary.add_row("points in the trial", str(len(data["labels"])))
    summary.add_row("model outputs left out", str(sum(outputs.values())))
    summary.add_row("actors", ", ".join(fits))
    summary.add_row("props", props_text(props))
    summary.add_row("markers fed per frame (max)", str(int(np.isfinite(fed[..., 0]).sum(axis=1).max(initial=0))))
    tally.add_rows(summary)
    for name, fit in fits.items():
        joints_known = np.all(np.isfinite(fit["joints_mm"]), axis=2)
        summary.add_row(f"{name}: joints known (mean of 20)", f"{joints_known.sum(axis=1).mean():.1f}")
    for prop in props:
        summary.add_row(f"prop {prop.name} found", f"{100.0 * tracks.found[prop.name][:done].mean():.1f} %")
    console.print(summary)
    if outputs:
        console.print(f"left out {outputs_text(outputs)} model outputs the trial stores as points (not markers)")
    if props and out.suffix.lower() in (".bvh", ".raw"):
        console.print(f"the props are not in {out.name} (a skeleton format): write .c3d, .trc or .csm to have them")
    if out.suffix.lower() == ".bvh":
        console.print(BVH_IMPORT_HINT)
    poses = None
    if out.suffix.lower() == ".bvh":
        poses = {path.name: distinct_poses(fit["joints_mm"], fit["rotations"]) for path, fit in zip(written, fits.values())}
    kept = ", ".join(str(p) for p in written)
    if interrupted:
        tally.report(bvh_poses=poses)
        exit_interrupted(f"after {done} of {len(points)} frames: {kept} written with {frames_text(done)}")
    tally.report(min_complete_pct, f"{kept} {'is' if len(written) == 1 else 'are'} written and kept", poses)
