"""Two synthetic actors walking side by side (issue 20's test scene): "a" in the thesis' suit and
"b" whose vest has its "back" marker 45 mm lower (two people's suits are never laid out alike), so
the first frame can tell the two apart. Rendered as a recorded session for the given cameras."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import irmocap
from irmocap import simulate

VEST_BACK_SHIFT_MM = np.array([0.0, 0.0, -45.0])


def models_of_b(actor: irmocap.SyntheticActor) -> list:
    models = actor.models()
    vest = models[1]
    markers = vest.markers_mm.copy()
    markers[vest.marker_names.index("back")] += VEST_BACK_SHIFT_MM
    models[1] = irmocap.RigidModel(vest.name, markers, vest.tolerance_mm, vest.position_marker, vest.marker_names,
                                   vest.max_tilt_deg, vest.marker_slack_mm, vest.skin_drift_mm)
    return models


def shift_back_of_b(markers_mm: np.ndarray, labels: list[str], vest_model) -> np.ndarray:
    """b's "back" marker where b's vest model has it: the vest's pose from its other markers (Kabsch)."""
    names = vest_model.marker_names
    rows = [labels.index(f"vest/{name}") for name in names]
    back = names.index("back")
    keep = [i for i in range(len(names)) if i != back]
    local, world = vest_model.markers_mm[keep], markers_mm[[rows[i] for i in keep]]
    lc, wc = local.mean(axis=0), world.mean(axis=0)
    u, _, vt = np.linalg.svd((local - lc).T @ (world - wc))
    d = np.sign(np.linalg.det(vt.T @ u.T))
    rotation = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    out = markers_mm.copy()
    out[rows[back]] = rotation @ (vest_model.markers_mm[back] + VEST_BACK_SHIFT_MM - lc) + wc
    return out


def duet_poses(frames: int, fps: float, apart_mm: float = 1000.0):
    """(markers (F, M, 3) of a then b, labels "a:..." / "b:...", truth {name: (F, 20, 3)}, a, b)."""
    a = irmocap.SyntheticActor(start_mm=(-500.0, -apart_mm / 2, 0.0))
    b = irmocap.SyntheticActor(start_mm=(-500.0, apart_mm / 2, 0.0))
    vest = b.models()[1]
    positions, truth_a, truth_b, labels = [], [], [], []
    for f in range(frames):
        pa, pb = a.pose("walking", f / fps), b.pose("walking", f / fps)
        positions.append(np.vstack([pa["markers_mm"], shift_back_of_b(pb["markers_mm"], pb["labels"], vest)]))
        truth_a.append(pa["truth_mm"])
        truth_b.append(pb["truth_mm"])
        labels = [f"a:{label}" for label in pa["labels"]] + [f"b:{label}" for label in pb["labels"]]
    return np.stack(positions), labels, {"a": np.stack(truth_a), "b": np.stack(truth_b)}, a, b


def write_duet(folder: Path, frames: int, fps: float, cameras: int = 3, apart_mm: float = 1000.0) -> dict:
    """folder/rec (the session), a.toml, a.mocap, b.toml, b.mocap; returns the truth {name: (F, 20, 3)}."""
    positions, labels, truth, a, b = duet_poses(frames, fps, apart_mm)
    irmocap.render_session(folder / "rec", simulate.thesis_rig(cameras), positions, fps, marker_names=labels)
    irmocap.save_models(folder / "a.toml", a.models())
    irmocap.save_models(folder / "b.toml", models_of_b(b))
    a.config().save(folder / "a.mocap")
    b.config().save(folder / "b.mocap")
    return truth


def actor_args(folder: Path) -> list[str]:
    """--actor a=... --actor b=... for the CLI."""
    return ["--actor", f"a={folder / 'a.toml'},{folder / 'a.mocap'}", "--actor", f"b={folder / 'b.toml'},{folder / 'b.mocap'}"]
