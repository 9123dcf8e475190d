"""Props in a recorded trial: taught from the trial's own labelled frames, then found again among
its unlabeled points, beside the actor (issue 20).

A prop of three or more markers (a hockey stick) is a rigid model, taught with the track layer's
teach_model from the first frame that shows all its markers and found by the ModelRecognizer, as
the actor's models are. A prop of one or two markers (a puck) has no shape to recognise: each of
its markers is followed from the frame it is first seen, the nearest free point to where its
motion puts it.

>>> props = teach_props(positions_mm, owners)            # owners: trial_subjects.split_subjects
>>> rigid = track_rigid_props(positions_mm, props)       # rigid.taken: the points they took
>>> track_point_props(positions_mm, props, rigid, free)  # free: points nobody else took
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import _core
from .trial_subjects import TrialOwners


@dataclass
class Prop:
    name: str
    marker_names: list[str]
    columns: list[int]                   # the trial's columns it was taught from (file order)
    model: _core.RigidModel | None       # a rigid body; None: its markers are followed one by one
    taught_frame: int                    # rigid: the frame taught from; else the first frame seen (-1: never)


@dataclass
class PropTracks:
    """Per prop: where its markers are in every frame and which of the fed points they were."""
    positions_mm: dict[str, np.ndarray] = field(default_factory=dict)    # (F, M, 3), NaN: not found
    # (a rigid prop's hidden marker: where its pose puts it)
    point_of_marker: dict[str, np.ndarray] = field(default_factory=dict)  # (F, M) column, -1: hidden
    found: dict[str, np.ndarray] = field(default_factory=dict)            # (F,) the prop found
    taken: np.ndarray | None = None                                       # (F, N) points taken by a prop


# A tolerance this much above the most a prop flexed in the trial's frames.
FLEX_MARGIN = 1.25


def flex_mm(frames_mm: np.ndarray) -> float:
    """How much a prop's marker distances vary over frames (F, M, 3) that show it all: the largest
    change of any distance from the first frame's. A hockey stick bends in a shot (by up to 10 mm
    over its 75 cm in hockey_ti003), which a rigid model's default 4 mm would not allow."""
    distances = np.linalg.norm(frames_mm[:, :, None] - frames_mm[:, None, :], axis=3)
    return float(np.max(np.abs(distances - distances[0]), initial=0.0))


def teach_props(positions_mm: np.ndarray, owners: TrialOwners, tolerance_mm: float = 4.0) -> list[Prop]:
    """The trial's props, in the order split_subjects found them. A rigid prop's shape is its
    first frame that shows all its markers; its tolerance `tolerance_mm`, or more where the frames
    that show it all say it flexes (flex_mm). A prop of 3+ markers none of whose frames shows them
    all is followed marker by marker instead (there is no shape to teach)."""
    props = []
    for name, columns in owners.props.items():
        names = [owners.marker_names[c] for c in columns]
        seen = np.isfinite(positions_mm[:, columns, 0])
        complete = np.flatnonzero(seen.all(axis=1))
        model = None
        if len(columns) >= 3 and len(complete):
            frame = int(complete[0])
            tolerance = max(tolerance_mm, FLEX_MARGIN * flex_mm(positions_mm[complete][:, columns]))
            try:
                model = _core.teach_model(name, positions_mm[frame, columns], marker_names=names,
                                          tolerance_mm=tolerance)
            except ValueError:
                model = None  # no frame to teach from (markers in a line, two on one spot): followed one by one
        if model is not None:
            props.append(Prop(name, names, columns, model, frame))
        else:
            first = np.flatnonzero(seen.any(axis=1))
            props.append(Prop(name, names, columns, None, int(first[0]) if len(first) else -1))
    return props


def track_rigid_props(frames_mm: np.ndarray, props: list[Prop]) -> PropTracks:
    """Finds the rigid props in every frame (in time order, one ModelRecognizer that tracks them)."""
    num_frames, num_points = frames_mm.shape[:2]
    tracks = PropTracks(taken=np.zeros((num_frames, num_points), dtype=bool))
    rigid = [p for p in props if p.model is not None]
    if not rigid:
        return tracks
    for prop in rigid:
        tracks.positions_mm[prop.name] = np.full((num_frames, len(prop.columns), 3), np.nan)
        tracks.point_of_marker[prop.name] = np.full((num_frames, len(prop.columns)), -1, dtype=np.int32)
        tracks.found[prop.name] = np.zeros(num_frames, dtype=bool)
    recognizer = _core.ModelRecognizer([p.model for p in rigid])
    for f in range(num_frames):
        rows = np.flatnonzero(np.all(np.isfinite(frames_mm[f]), axis=1))
        matches = recognizer.recognize(frames_mm[f, rows]) if len(rows) else {}
        for prop in rigid:
            match = matches.get(prop.name)
            if match is None or not match.found:
                continue
            points = np.asarray(match.point_of_marker)
            seen = points >= 0
            tracks.found[prop.name][f] = True
            # Its markers as measured; a hidden one where the found pose puts it.
            tracks.positions_mm[prop.name][f] = match.marker_in_world
            tracks.positions_mm[prop.name][f, seen] = frames_mm[f, rows[points[seen]]]
            tracks.point_of_marker[prop.name][f, seen] = rows[points[seen]]
            tracks.taken[f, rows[points[seen]]] = True
    return tracks


class PointFollower:
    """One marker from frame to frame: the nearest free point within `gate_mm` (plus the distance it
    moved in its last frame, plus as much for every frame it was not seen) of where its last two
    positions put it. Unseen for more than `coast_frames` it is lost for good: a lone marker has no
    shape that would tell it from any other point when it comes back."""

    def __init__(self, start_mm: np.ndarray, gate_mm: float = 50.0, coast_frames: int = 10) -> None:
        self.last_mm = np.asarray(start_mm, dtype=float)
        self.velocity_mm = np.zeros(3)  # per frame
        self.gate_mm = gate_mm
        self.coast_frames = coast_frames
        self.unseen = 0
        self.lost = False

    def step(self, points_mm: np.ndarray, free: np.ndarray) -> int:
        """The row of `points_mm` (among `free` ones) that is the marker in this frame, or -1."""
        if self.lost:
            return -1
        gap = self.unseen + 1
        predicted = self.last_mm + gap * self.velocity_mm
        gate = self.gate_mm + gap * float(np.linalg.norm(self.velocity_mm))
        distances = np.linalg.norm(points_mm - predicted, axis=1)
        distances[~free | ~np.isfinite(distances)] = np.inf
        row = int(np.argmin(distances)) if len(distances) else -1
        if row < 0 or distances[row] > gate:
            self.unseen += 1
            self.lost = self.unseen > self.coast_frames
            return -1
        self.velocity_mm = (points_mm[row] - self.last_mm) / gap
        self.last_mm = points_mm[row].copy()
        self.unseen = 0
        return row


def track_point_props(frames_mm: np.ndarray, props: list[Prop], tracks: PropTracks, free: np.ndarray,
                      start_mm: dict[str, np.ndarray]) -> None:
    """Follows the markers of the props without a model (found is 'any marker followed'), from the
    frame each prop was first seen; `free` (F, N): the points no actor or rigid prop took;
    start_mm: prop name -> (M, 3) its markers where first seen. Adds them to `tracks`."""
    num_frames = frames_mm.shape[0]
    free = free.copy()
    for prop in props:
        if prop.model is not None:
            continue
        count = len(prop.columns)
        tracks.positions_mm[prop.name] = np.full((num_frames, count, 3), np.nan)
        tracks.point_of_marker[prop.name] = np.full((num_frames, count), -1, dtype=np.int32)
        tracks.found[prop.name] = np.zeros(num_frames, dtype=bool)
        if prop.taught_frame < 0:
            continue
        followers = [PointFollower(start) for start in start_mm[prop.name]]
        for f in range(prop.taught_frame, num_frames):
            for m, follower in enumerate(followers):
                if not np.all(np.isfinite(follower.last_mm)):
                    continue  # a marker of the prop never seen where the prop was first seen
                row = follower.step(frames_mm[f], free[f])
                if row < 0:
                    continue
                free[f, row] = False  # two markers of one prop never take the same point
                tracks.positions_mm[prop.name][f, m] = frames_mm[f, row]
                tracks.point_of_marker[prop.name][f, m] = row
                tracks.found[prop.name][f] = True
                if tracks.taken is not None:
                    tracks.taken[f, row] = True
