"""Labelled marker trials (a lab's C3D or TRC file) for subject calibration: the labels without
subject prefixes, the frames, the static frame to teach from, and the subjects of a static that
holds several people (Vicon prefixes each subject's labels with its name: "Anna:LASI", "Bo:LASI").

>>> trial = read_labelled_trial("static.c3d")
>>> marker_set = MarkerSet.choose("plug-in-gait", trial.labels)
>>> frame = static_frame(trial, marker_set.required_labels())
>>> taught = teach_from_labelled_static(marker_set, trial.labels, trial.positions_mm[frame])
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable

import numpy as np

from ._core import read_c3d, read_trc


@dataclass
class LabelledTrial:
    path: Path
    labels: list[str]          # per column, without a subject prefix ("Reed:LASI" -> "LASI")
    positions_mm: np.ndarray   # (frames, markers, 3), NaN where a marker was not seen
    rate_hz: float
    prefixes: list[str] = field(default_factory=list)  # per column, the subject prefix ("Reed") or ""


def read_labelled_trial(path: str | Path) -> LabelledTrial:
    """Reads a C3D or TRC file. A label that appears twice keeps its first column (the others
    are renamed "<label>#2", ...); samples at the origin count as unseen (C3D's convention)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".c3d", ".trc"):
        raise ValueError(f"{path}: a labelled trial is a .c3d or .trc file")
    data = (read_c3d if suffix == ".c3d" else read_trc)(path)
    positions = np.array(data["positions_mm"], dtype=float)
    positions[np.all(positions == 0.0, axis=2)] = np.nan
    prefixes = [raw.rpartition(":")[0].strip() for raw in data["labels"]]
    return LabelledTrial(path, _unique([raw.split(":")[-1].strip() for raw in data["labels"]]), positions,
                         float(data["rate_hz"]) or 100.0, prefixes)


def _unique(names: list[str]) -> list[str]:
    """A name that appears twice keeps its first column; the others become "<name>#2", ..."""
    labels, seen = [], {}
    for label in names:
        seen[label] = seen.get(label, 0) + 1
        labels.append(label if seen[label] == 1 else f"{label}#{seen[label]}")
    return labels


def trial_subjects(trial: LabelledTrial, is_person: Callable[[list[str]], bool]) -> list[str]:
    """The people of a static by its label prefixes, in the order of their first column: each
    prefix whose labels `is_person` takes (they fit the marker set; a prop's "Stick:1" do not).
    [] or one name: the static holds one subject (taught as before)."""
    people = []
    for prefix in dict.fromkeys(p for p in trial.prefixes if p):
        if is_person(subject_trial(trial, prefix).labels):
            people.append(prefix)
    return people


def subject_trial(trial: LabelledTrial, subject: str) -> LabelledTrial:
    """The columns of one subject (its prefix), labelled without it."""
    columns = [c for c, p in enumerate(trial.prefixes) if p == subject]
    names = [trial.labels[c].split("#")[0] for c in columns]
    return replace(trial, labels=_unique(names), positions_mm=trial.positions_mm[:, columns],
                   prefixes=[subject] * len(columns))


def static_frame(trial: LabelledTrial, required: list[str], frame: int | None = None) -> int:
    """The frame to teach from: `frame` when given (it must show every required marker), else the
    middle one of the frames that show them all. ValueError naming what is missing."""
    missing = [label for label in required if label not in trial.labels]
    if missing:
        raise ValueError(f"{trial.path} has no markers labelled {', '.join(missing)}")
    columns = [trial.labels.index(label) for label in required]
    seen = np.all(np.isfinite(trial.positions_mm[:, columns, 0]), axis=1)
    if frame is not None:
        if not 0 <= frame < len(seen):
            raise ValueError(f"{trial.path} has frames 0..{len(seen) - 1}")
        if not seen[frame]:
            hidden = [required[i] for i, c in enumerate(columns) if not np.isfinite(trial.positions_mm[frame, c, 0])]
            raise ValueError(f"{trial.path}: frame {frame} does not show {', '.join(hidden)}")
        return frame
    complete = np.flatnonzero(seen)
    if len(complete) == 0:
        counts = np.isfinite(trial.positions_mm[:, columns, 0]).sum(axis=0)
        never = [required[i] for i in np.flatnonzero(counts == 0)]
        what = f"{', '.join(never)} never seen" if never else "never all seen in one frame"
        raise ValueError(f"{trial.path}: no frame shows every marker of the set ({what}); label the gaps or pass --frame")
    return int(complete[len(complete) // 2])
