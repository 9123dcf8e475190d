"""``irmocap teach``: rigid models and the actor from one frame (SYSTEM.md §4): the initial pose
(the actor in a T-pose teaches the cap, the vest and every limb distance) or one model from chosen
markers of a frame."""

from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from .. import _core
from ..labelled_trial import read_labelled_trial, static_frame, subject_trial, trial_subjects
from .common import console, friendly_errors, open_session, parse_actor_options, table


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


def parse_teach_actors(ctx, param, values: tuple[str, ...]) -> tuple[str | None, tuple]:
    """--actor NAME (the actor's name; once) or, for a static of several subjects, NAME=models.toml,
    actor.mocap per subject to teach (parse_actor_options): (name or None, ((name, models, mocap), ...))."""
    plain = [value for value in values if "=" not in value]
    subjects = tuple(value for value in values if "=" in value)
    if len(plain) > 1:
        raise click.BadParameter("give the actor's name once (--actor NAME), or NAME=models.toml,actor.mocap for "
                                 "each subject of the static", ctx=ctx, param=param)
    if plain and subjects:
        raise click.BadParameter("give either --actor NAME (one actor) or NAME=models.toml,actor.mocap for each "
                                 "subject, not both", ctx=ctx, param=param)
    return (plain[0] if plain else None), parse_actor_options(ctx, param, subjects)


def fits_marker_set(marker_set_name: str, labels: list[str]) -> bool:
    """The labels are a person's of the marker set (its required markers are all labelled)."""
    try:
        _core.MarkerSet.choose(marker_set_name, labels)
    except ValueError:
        return False
    return True


def subject_file(path: Path, subject: str) -> Path:
    """models.toml -> models_Anna.toml: each subject's file of a static of several."""
    return path.with_name(f"{path.stem}_{subject}{path.suffix}")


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
@click.option("--actor", "actor_option", multiple=True, metavar="NAME | NAME=MODELS,MOCAP", callback=parse_teach_actors,
              help="The actor's name [default: actor]. With --markerset on a static of several subjects (labels "
                   "prefixed by each one's name, 'Anna:LASI'): NAME=models.toml,actor.mocap teaches subject NAME into "
                   "those files (repeat for each); without it every subject is taught, into --models and --mocap "
                   "named after it (models_Anna.toml, ...).")
@click.option("--rom", "rom_path", type=click.Path(path_type=Path), default=None,
              help="With --markerset: a labelled range-of-motion trial of the same subject (C3D/TRC, the static's "
                   "labels): the limb distances' shells, the skin's drift and the loose markers' slack widen to "
                   "what the subject does in it, where it goes beyond the static's defaults; a model whose "
                   "static layout the trial does not hold takes the trial's mean shape.")
@click.option("--list", "list_markers", is_flag=True, help="Print the frame's markers with their indices and stop.")
@click.option("--overwrite", is_flag=True, help="Replace existing files (or a model of the same name).")
@friendly_errors
def teach(source: Path, frame: int | None, marker_set_name: str | None, models_path: Path | None,
          mocap_path: Path | None, model_name: str | None, markers: str | None, tolerance_mm: float,
          actor_option: tuple, rom_path: Path | None, list_markers: bool, overwrite: bool) -> None:
    """Teach models from one frame of SOURCE (a recorded session folder, or a C3D/TRC file).

    Without --model: the initial pose. The actor stands in a T-pose; the cap, the vest and the limb
    markers are found, 'head' and 'vest' taught and the limb distances measured; --models and
    --mocap are written. With --model NAME --markers i,j,k: one rigid model (a tool, a prop) from
    those markers, added to --models. With --markerset: SOURCE is a lab's labelled static trial
    (the subject standing still); the set's models and the actor are taught from its labels. A static
    of several subjects (each one's labels prefixed by its name, as Vicon writes them: "Anna:LASI")
    teaches one models.toml and .mocap per subject, to give `label` and `replay` as --actor.

    \b
    Example:
      irmocap teach takes/tpose --models actor/models.toml --mocap actor/actor.mocap
      irmocap teach static.c3d --markerset plug-in-gait --models subject/models.toml --mocap subject/subject.mocap
      irmocap teach static.c3d --markerset plug-in-gait --rom rom.c3d --models subject/models.toml --mocap subject/subject.mocap
      irmocap teach duet_static.c3d --markerset plug-in-gait --actor Anna=anna/models.toml,anna/anna.mocap --actor Bo=bo/models.toml,bo/bo.mocap
      irmocap teach takes/wand --frame 10 --list
      irmocap teach takes/wand --frame 10 --model wand --markers 0,2,5 --models actor/models.toml
    """
    actor, subjects = actor_option
    actor = actor or "actor"
    if subjects and marker_set_name is None:
        raise click.UsageError("--actor NAME=models.toml,actor.mocap teaches a subject of a labelled static: give "
                               "--markerset (the initial pose takes the actor's name: --actor NAME)")
    if rom_path is not None and marker_set_name is None:
        raise click.UsageError("--rom refines a subject taught from a labelled static: give --markerset too")
    if marker_set_name is not None:
        return teach_labelled_static(source, marker_set_name, frame, models_path, mocap_path, actor, overwrite,
                                     subjects, rom_path)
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


def read_rom_trial(rom_path: Path | None):
    """The range-of-motion trial of --rom (None without it)."""
    if rom_path is None:
        return None
    if not rom_path.is_file():
        raise click.ClickException(f"{rom_path} does not exist (--rom is a labelled .c3d or .trc trial)")
    try:
        return read_labelled_trial(rom_path)
    except ValueError as error:
        raise click.ClickException(str(error)) from None


def learn_rom(marker_set, taught: dict, rom) -> dict:
    """`taught` refined by the range-of-motion trial `rom` (unchanged without one)."""
    if rom is None:
        return taught
    try:
        return _core.learn_from_range_of_motion(marker_set, taught, rom.labels, rom.positions_mm)
    except ValueError as error:
        raise click.ClickException(f"--rom {rom.path}: {error}") from None


def teach_labelled_static(source: Path, marker_set_name: str, frame: int | None, models_path: Path | None,
                          mocap_path: Path | None, actor: str, overwrite: bool, subjects: tuple = (),
                          rom_path: Path | None = None) -> None:
    """``teach --markerset``: subject calibration from a lab's labelled static trial (one subject, or
    one models/mocap pair per subject of a static of several)."""
    if subjects and (models_path is not None or mocap_path is not None):
        raise click.UsageError("give either --actor NAME=models.toml,actor.mocap for each subject or --models and "
                               "--mocap, not both")
    if not subjects and (models_path is None or mocap_path is None):
        raise click.UsageError("--markerset teaches the models and the actor: give --models and --mocap")
    if not source.is_file():
        raise click.ClickException(f"{source} does not exist (with --markerset SOURCE is a labelled .c3d or .trc file)")
    trial = read_labelled_trial(source)
    rom = read_rom_trial(rom_path)
    people = trial_subjects(trial, lambda labels: fits_marker_set(marker_set_name, labels))
    if subjects or len(people) > 1:
        if not subjects:
            subjects = tuple((name, subject_file(models_path, name), subject_file(mocap_path, name)) for name in people)
        return teach_subjects(source, trial, people, marker_set_name, frame, subjects, overwrite, rom)
    for path in (models_path, mocap_path):
        if path.exists() and not overwrite:
            raise click.ClickException(f"{path} exists: choose another name or pass --overwrite")
    marker_set = _core.MarkerSet.choose(marker_set_name, trial.labels)
    chosen = static_frame(trial, marker_set.required_labels(), frame)
    taught = _core.teach_from_labelled_static(marker_set, trial.labels, trial.positions_mm[chosen], actor=actor)
    taught = learn_rom(marker_set, taught, rom)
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


def teach_subjects(source: Path, trial, people: list[str], marker_set_name: str, frame: int | None,
                   subjects: tuple, overwrite: bool, rom=None) -> None:
    """One models.toml and .mocap per subject of a static of several (each one's prefixed labels),
    every subject taught before any file is written; warns where two subjects' models could be
    taken for each other (the suits are too alike for recognition to tell them apart)."""
    missing = [name for name, _, _ in subjects if name not in people]
    if missing:
        raise click.ClickException(f"{source} has no subject '{missing[0]}': its subjects (label prefixes) are "
                                   f"{', '.join(people) if people else 'none (its labels carry no prefix)'}")
    for _, models_path, mocap_path in subjects:
        for path in (models_path, mocap_path):
            if path.exists() and not overwrite:
                raise click.ClickException(f"{path} exists: choose another name or pass --overwrite")
    taught_of = {}
    summary = table(f"{source.name}: {len(subjects)} subjects", ["Subject", "frame", "marker set", "models"])
    for name, _, _ in subjects:
        own = subject_trial(trial, name)
        marker_set = _core.MarkerSet.choose(marker_set_name, own.labels)
        try:
            chosen = static_frame(own, marker_set.required_labels(), frame)
        except ValueError as error:
            raise click.ClickException(f"subject {name}: {error}") from None
        taught = _core.teach_from_labelled_static(marker_set, own.labels, own.positions_mm[chosen], actor=name)
        taught = learn_rom(marker_set, taught, None if rom is None else subject_trial(rom, name))
        taught_of[name] = taught
        summary.add_row(name, str(chosen), marker_set.name, ", ".join(m.name for m in taught["models"]))
    names = list(taught_of)
    for i, name in enumerate(names):  # each pair of subjects once; a model's own symmetry is in its notes
        for other in names[i + 1:]:
            for model in taught_of[name]["models"]:
                own = set(_core.check_distinct(model, []))
                for problem in _core.check_distinct(model, taught_of[other]["models"]):
                    if problem not in own:
                        console.print(f"[yellow]warning: {name}'s and {other}'s models: {problem}", soft_wrap=True)
    for name, models_path, mocap_path in subjects:
        for path in (models_path, mocap_path):
            path.parent.mkdir(parents=True, exist_ok=True)
        _core.save_models(models_path, taught_of[name]["models"])
        taught_of[name]["config"].save(mocap_path)
    console.print(summary)
    for name, taught in taught_of.items():
        for note in taught["notes"]:
            console.print(f"note: {name}: {note}")
    untaught = [p for p in people if p not in taught_of]
    if untaught:
        console.print(f"not taught: {', '.join(untaught)} (no --actor for them)")
    arguments = " ".join(f"--actor {name}={models},{mocap}" for name, models, mocap in subjects)
    written = ", ".join(f"{models} and {mocap}" for _, models, mocap in subjects)
    console.print(f"wrote {written}; label or replay them with\n  {arguments}", soft_wrap=True)
