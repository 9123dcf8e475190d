"""``irmocap teach``: rigid models and the actor from one frame (SYSTEM.md §4): the initial pose
(the actor in a T-pose teaches the cap, the vest and every limb distance) or one model from chosen
markers of a frame."""

from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from .. import _core
from ..labelled_trial import read_labelled_trial, static_frame
from .common import console, friendly_errors, open_session, table


def frame_points(source: Path, frame: int) -> tuple[np.ndarray, int]:
    """The 3D markers of `frame` and how many ghost candidates were left out: from a C3D/TRC file,
    or reconstructed from a recorded session (confirmed markers only)."""
    if source.suffix.lower() in (".c3d", ".trc"):
        if not source.is_file():
            raise click.ClickException(f"{source} does not exist")
        data = (_core.read_c3d if source.suffix.lower() == ".c3d" else _core.read_trc)(source)
        markers = [kind == "marker" for kind in data["point_kinds"]]  # not a lab's model outputs (angles, ...)
        positions = np.asarray(data["positions_mm"], dtype=float)[:, markers]
        if not 0 <= frame < len(positions):
            raise click.BadParameter(f"{source} has frames 0..{len(positions) - 1}", param_hint="--frame")
        points = positions[frame]
        return points[np.all(np.isfinite(points), axis=1)], 0
    with open_session(source, None, None, None) as s:
        if s.frame_count is not None and not 0 <= frame < s.frame_count:
            raise click.BadParameter(f"{source} has frames 0..{s.frame_count - 1}", param_hint="--frame")
        if frame > 0:
            s.seek(frame)
        for fc in s:
            reconstruction = fc.reconstruction
            status = reconstruction["status"]
            return (reconstruction["positions"][status == _core.MARKER_CONFIRMED],
                    int(np.sum(status == _core.MARKER_AMBIGUOUS)))
    raise click.ClickException(f"{source} delivered no frame {frame}")


def parse_markers(text: str, available: int) -> list[int]:
    try:
        indices = [int(v) for v in text.split(",")]
    except ValueError:
        raise click.BadParameter(f"'{text}' is not a comma-separated list of marker indices", param_hint="--markers") from None
    bad = [i for i in indices if not 0 <= i < available]
    if bad or len(set(indices)) != len(indices) or len(indices) < 3:
        raise click.BadParameter(f"give at least 3 different indices in 0..{available - 1} (see --list)",
                                 param_hint="--markers")
    return indices


@click.command()
@click.argument("source", type=click.Path(path_type=Path))
@click.option("--frame", default=None, type=click.IntRange(min=0),
              help="The frame to teach from [default: 0; with --markerset the middle frame that shows every marker].")
@click.option("--markerset", "marker_set_name", default=None,
              help="SOURCE is a labelled static trial (C3D/TRC) of this marker set: a built-in ("
                   + ", ".join(_core.builtin_marker_set_names()) + ") or a markerset.toml file.")
@click.option("--models", "models_path", type=click.Path(path_type=Path), default=None,
              help="models.toml to write (initial pose) or to add the model to (--model).")
@click.option("--mocap", "mocap_path", type=click.Path(path_type=Path), default=None,
              help="Initial pose: the actor's .mocap to write (limb distances measured from the pose).")
@click.option("--model", "model_name", default=None, help="Teach one model with this name from --markers.")
@click.option("--markers", default=None, help="With --model: indices of the frame's markers (see --list), e.g. 0,3,5,7.")
@click.option("--tolerance-mm", default=4.0, show_default=True, type=click.FloatRange(min=0.1, max=100.0),
              help="With --model: distance tolerance of the new model.")
@click.option("--actor", default="actor", show_default=True, help="Initial pose: the actor's name.")
@click.option("--list", "list_markers", is_flag=True, help="Print the frame's markers with their indices and stop.")
@click.option("--overwrite", is_flag=True, help="Replace existing files (or a model of the same name).")
@friendly_errors
def teach(source: Path, frame: int | None, marker_set_name: str | None, models_path: Path | None,
          mocap_path: Path | None, model_name: str | None, markers: str | None, tolerance_mm: float, actor: str,
          list_markers: bool, overwrite: bool) -> None:
    """Teach models from one frame of SOURCE (a recorded session folder, or a C3D/TRC file).

    Without --model: the initial pose. The actor stands in a T-pose; the cap, the vest and the limb
    markers are found, 'head' and 'vest' taught and the limb distances measured; --models and
    --mocap are written. With --model NAME --markers i,j,k: one rigid model (a tool, a prop) from
    those markers, added to --models. With --markerset: SOURCE is a lab's labelled static trial
    (the subject standing still); the set's models and the actor are taught from its labels.

    \b
    Example:
      irmocap teach takes/tpose --models actor/models.toml --mocap actor/actor.mocap
      irmocap teach static.c3d --markerset plug-in-gait --models subject/models.toml --mocap subject/subject.mocap
      irmocap teach takes/wand --frame 10 --list
      irmocap teach takes/wand --frame 10 --model wand --markers 0,2,5 --models actor/models.toml
    """
    if marker_set_name is not None:
        return teach_labelled_static(source, marker_set_name, frame, models_path, mocap_path, actor, overwrite)
    frame = 0 if frame is None else frame
    points, ghosts = frame_points(source, frame)
    if list_markers:
        listing = table(f"{source.name}, frame {frame}: {len(points)} markers", ["index", "x mm", "y mm", "z mm"])
        for i, p in enumerate(points):
            listing.add_row(str(i), *(f"{v:.1f}" for v in p))
        console.print(listing)
        return
    if models_path is None:
        raise click.UsageError("give --models (the models.toml to write)")
    if model_name is not None:
        if markers is None:
            raise click.UsageError("--model needs --markers (indices from --list)")
        chosen = parse_markers(markers, len(points))
        existing = _core.load_models(models_path) if models_path.exists() else []
        if any(m.name == model_name for m in existing) and not overwrite:
            raise click.ClickException(f"{models_path} already has a model '{model_name}': pass --overwrite to replace it")
        model = _core.teach_model(model_name, points[chosen], tolerance_mm=tolerance_mm)
        others = [m for m in existing if m.name != model_name]
        for problem in _core.check_distinct(model, others):
            console.print(f"[yellow]warning: {problem}")
        _core.save_models(models_path, others + [model])
        console.print(f"{models_path}: model '{model_name}' with {len(chosen)} markers")
        return
    if mocap_path is None:
        raise click.UsageError("the initial pose writes the actor too: give --mocap")
    for path in (models_path, mocap_path):
        if path.exists() and not overwrite:
            raise click.ClickException(f"{path} exists: choose another name or pass --overwrite")
    try:
        taught = _core.teach_from_initial_pose(points, actor=actor)
    except ValueError as error:
        hint = (f" ({ghosts} ghost candidates of this frame were left out: teach from a frame that more cameras "
                "see clearly)") if ghosts else ""
        raise click.ClickException(f"{error}{hint}") from None
    for path in (models_path, mocap_path):
        path.parent.mkdir(parents=True, exist_ok=True)  # the actor's folder, as --markerset makes it
    _core.save_models(models_path, taught["models"])
    taught["config"].save(mocap_path)
    summary = table(f"initial pose from {source.name}, frame {frame}", ["Joint", "marker"])
    for joint, point in taught["labels"].items():
        summary.add_row(joint, str(point))
    console.print(summary)
    for note in taught["notes"]:
        console.print(f"note: {note}")
    console.print(f"wrote {models_path} ({', '.join(m.name for m in taught['models'])}) and {mocap_path}")


def teach_labelled_static(source: Path, marker_set_name: str, frame: int | None, models_path: Path | None,
                          mocap_path: Path | None, actor: str, overwrite: bool) -> None:
    """``teach --markerset``: subject calibration from a lab's labelled static trial."""
    if models_path is None or mocap_path is None:
        raise click.UsageError("--markerset teaches the models and the actor: give --models and --mocap")
    for path in (models_path, mocap_path):
        if path.exists() and not overwrite:
            raise click.ClickException(f"{path} exists: choose another name or pass --overwrite")
    if not source.is_file():
        raise click.ClickException(f"{source} does not exist (with --markerset SOURCE is a labelled .c3d or .trc file)")
    trial = read_labelled_trial(source)
    marker_set = _core.MarkerSet.choose(marker_set_name, trial.labels)
    chosen = static_frame(trial, marker_set.required_labels(), frame)
    taught = _core.teach_from_labelled_static(marker_set, trial.labels, trial.positions_mm[chosen], actor=actor)
    for path in (models_path, mocap_path):
        path.parent.mkdir(parents=True, exist_ok=True)
    _core.save_models(models_path, taught["models"])
    taught["config"].save(mocap_path)
    summary = table(f"{source.name}, frame {chosen}: marker set {marker_set.name}", ["Model / joint", "markers"])
    for model in marker_set.models:
        summary.add_row(f"{model.name} ({model.role})", " ".join(model.markers))
    for joint, labels in marker_set.joints.items():
        summary.add_row(joint, " ".join(labels))
    console.print(summary)
    for note in taught["notes"]:
        console.print(f"note: {note}")
    console.print(f"wrote {models_path} ({', '.join(m.name for m in taught['models'])}) and {mocap_path}")
