"""Simulator helpers: thesis-layout rigs, scenes from real trials, ground truth of rendered sessions.

The images themselves are rendered in C++ (:func:`irmocap.render_session`); this module builds
its inputs and reads back what it wrote into ``<session>/truth/``.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import _core
from .sample_data import WalkingTrial, body_proxy_capsules, load_walking_trial

#: Blob states written by the simulator (truth/blobs.csv), as codes.
BLOB_STATES = ("visible", "occluded_by_body", "hidden_by_marker", "dropped", "outside_image", "absent")


#: Thesis-layout rigs (C++ ``irmocap::ThesisRig``): ``thesis_rig(2)`` is the nearly parallel pair.
thesis_rig = _core.thesis_rig


@dataclass
class Scene:
    """Per-frame marker positions for the simulator."""

    positions_mm: np.ndarray  # (frames, markers, 3), NaN = absent
    labels: list[str]
    rate_hz: float
    occluders: np.ndarray | None  # (frames, capsules, 7) body proxy, or None
    first_frame: int  # index of the first used frame in the source trial


def walking_scene(
    trial: WalkingTrial | None = None, *, volume_half_depth_mm: float = 1000.0, body_proxy: bool = True
) -> Scene:
    """The real walking trial, cut to the frames where the pelvis is inside a 2 m deep volume
    centred on X = 0 (the thesis' 2 x 2 x 2 m volume)."""
    trial = trial or load_walking_trial()
    positions = np.asarray(trial.positions_mm, dtype=np.float64)
    pelvis = [trial.labels.index(name) for name in ("LASI", "RASI", "LPSI", "RPSI", "SACR") if name in trial.labels]
    pelvis_x = np.nanmean(positions[:, pelvis, 0], axis=1)
    frames = np.flatnonzero(np.abs(pelvis_x) <= volume_half_depth_mm)
    if frames.size == 0:
        raise ValueError("no frame of the trial lies inside the volume")
    cut = positions[frames[0] : frames[-1] + 1]
    occluders = body_proxy_capsules(cut, trial.labels) if body_proxy else None
    return Scene(cut, list(trial.labels), float(trial.rate_hz), occluders, int(frames[0]))


#: The capture volume of the walking sessions (world mm, Z up): the 2 m deep walk plus margins.
#: Pass it to the reconstruction (``walking_volume_options()``) to rule out ghosts outside it.
WALKING_VOLUME_MIN_MM = (-1800.0, -1200.0, -200.0)
WALKING_VOLUME_MAX_MM = (1800.0, 1800.0, 2300.0)


def walking_volume_options() -> _core.ReconstructorOptions:
    """Reconstruction options that drop candidates outside the walking sessions' volume."""
    return _core.ReconstructorOptions(
        use_volume=True, volume_min_mm=WALKING_VOLUME_MIN_MM, volume_max_mm=WALKING_VOLUME_MAX_MM
    )


def labelled_walk(path: str | Path) -> WalkingTrial:
    """A lab's labelled walking trial (C3D/TRC, Plug-in-Gait labels) as a :class:`WalkingTrial` the
    simulator can render: only the physical markers of the set (not the model's angles and
    centres), turned about the vertical so that the pelvis travels along +X, and centred so that
    the middle of its path lies at X = Y = 0 (the thesis' volume)."""
    from .labelled_trial import read_labelled_trial

    trial = read_labelled_trial(path)
    marker_set = _core.MarkerSet.choose("plug-in-gait", trial.labels)
    keep = [i for i, label in enumerate(trial.labels) if label in set(marker_set.markers)]
    labels = [trial.labels[i] for i in keep]
    positions = trial.positions_mm[:, keep].astype(np.float64)
    pelvis = [labels.index(name) for name in ("LASI", "RASI", "LPSI", "RPSI", "SACR") if name in labels]
    path_xy = np.nanmean(positions[:, pelvis, :2], axis=1)
    path_xy = path_xy[np.all(np.isfinite(path_xy), axis=1)]
    if len(path_xy) < 2:
        raise ValueError(f"{path}: the pelvis is seen in fewer than 2 frames")
    travel = path_xy[-1] - path_xy[0]
    angle = -np.arctan2(travel[1], travel[0])
    c, s = np.cos(angle), np.sin(angle)
    turned = positions.copy()
    turned[..., 0] = c * positions[..., 0] - s * positions[..., 1]
    turned[..., 1] = s * positions[..., 0] + c * positions[..., 1]
    turned_path = path_xy @ np.array([[c, s], [-s, c]])
    middle = 0.5 * (turned_path.min(axis=0) + turned_path.max(axis=0))
    turned[..., 0] -= middle[0]
    turned[..., 1] -= middle[1]
    return WalkingTrial(turned.astype(np.float32), labels, trial.rate_hz, source=str(path))


def walking_target_mm(scene: Scene) -> tuple[float, float, float]:
    """A camera target at the middle of the scene's markers (X = 0, mean Y, Z = 1000 mm)."""
    return (0.0, float(np.nanmean(scene.positions_mm[..., 1])), 1000.0)


def render_walking_session(
    folder: str | Path,
    *,
    num_cameras: int = 2,
    options: _core.SyntheticOptions | None = None,
    storage: str = "png",
    overwrite: bool = False,
    body_proxy: bool = True,
    max_frames: int | None = None,
    rig: _core.Rig | None = None,
    trial: WalkingTrial | None = None,
) -> Path:
    """Render a real walking trial (the built-in one unless `trial` is given, see
    :func:`labelled_walk`) as seen by `num_cameras` thesis-layout VGA cameras."""
    scene = walking_scene(trial, body_proxy=body_proxy)
    if rig is None:
        rig = thesis_rig(num_cameras, target_mm=walking_target_mm(scene))
    positions, occluders = scene.positions_mm, scene.occluders
    if max_frames is not None:
        positions = positions[:max_frames]
        occluders = occluders[:max_frames] if occluders is not None else None
    _core.render_session(
        str(folder),
        rig,
        positions,
        scene.rate_hz,
        options or _core.SyntheticOptions(),
        occluders=occluders,
        marker_names=scene.labels,
        storage=storage,
        overwrite=overwrite,
    )
    return Path(folder)


@dataclass
class SessionTruth:
    """What the simulator rendered: 3D positions and, per camera and frame, every blob."""

    positions_mm: np.ndarray  # (frames, markers, 3)
    marker_names: list[str]
    cameras: list[str]
    blobs: np.ndarray  # structured: frame, camera, marker, u_px, v_px, radius_px, depth_mm, state, min_gap_px, nearest_marker, visible_fraction

    def blobs_of(self, frame: int, camera: int) -> np.ndarray:
        b = self.blobs
        return b[(b["frame"] == frame) & (b["camera"] == camera)]


def load_truth(session_folder: str | Path) -> SessionTruth:
    """Read ``truth/markers3d.csv`` and ``truth/blobs.csv`` of a simulator session."""
    folder = Path(session_folder)
    truth = folder / "truth"
    if not (truth / "markers3d.csv").exists():
        raise FileNotFoundError(f"{truth}: no simulator ground truth in this session")
    rows = list(csv.DictReader(open(truth / "markers3d.csv", newline="")))
    frames = max(int(r["frame"]) for r in rows) + 1
    markers = max(int(r["marker"]) for r in rows) + 1
    positions = np.full((frames, markers, 3), np.nan)
    names = [""] * markers
    for r in rows:
        f, m = int(r["frame"]), int(r["marker"])
        positions[f, m] = (float(r["x_mm"]), float(r["y_mm"]), float(r["z_mm"]))
        names[m] = r["name"]
    blob_rows = list(csv.DictReader(open(truth / "blobs.csv", newline="")))
    cameras: list[str] = []
    for r in blob_rows:
        if r["camera"] not in cameras:
            cameras.append(r["camera"])
    dtype = [
        ("frame", np.int32), ("camera", np.int32), ("marker", np.int32), ("u_px", np.float64), ("v_px", np.float64),
        ("radius_px", np.float64), ("depth_mm", np.float64), ("state", np.int32), ("min_gap_px", np.float64),
        ("nearest_marker", np.int32), ("visible_fraction", np.float64),
    ]
    blobs = np.array(
        [
            (
                int(r["frame"]), cameras.index(r["camera"]), int(r["marker"]), float(r["u_px"]), float(r["v_px"]),
                float(r["radius_px"]), float(r["depth_mm"]), BLOB_STATES.index(r["state"]), float(r["min_gap_px"]),
                int(r["nearest_marker"]), float(r.get("visible_fraction") or 1.0),
            )
            for r in blob_rows
        ],
        dtype=dtype,
    )
    return SessionTruth(positions, names, cameras, blobs)
