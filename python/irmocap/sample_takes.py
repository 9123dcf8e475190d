"""Sample takes for the walk-through's calibration and teaching steps, rendered by the simulator so
that every command of the README runs on built-in data (`irmocap demo --wand`, `demo --tpose`):

- a wand wave, an L-frame on the floor and an empty volume with static reflections, seen by a
  ring of cameras, each take carrying the rig a user starts from (the true lenses, camera poses as
  measured with a tape: a few hundred millimetres and degrees off), with the true rig beside them;
- a T-pose of the actor in the thesis' suit, to teach its models and limb distances from.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import _core

WAND_MM = 500.0  # the simulated wand: two markers this far apart
LFRAME_MARKER_HEIGHT_MM = 7.0  # the L-frame's marker centres above the floor
CALIBRATION_FPS = 100.0
WAND_FRAMES = 300  # 3 s of waving
LFRAME_FRAMES = 20
EMPTY_FRAMES = 150  # 1.5 s of the empty volume (`irmocap mask` needs at least 25 frames)
WAND_VOLUME_HALF_SIZE_MM = (900.0, 900.0, 600.0)
# How far the rig a user measures by hand is off the truth (issue 19 tried 264 mm and 10 degrees).
NOMINAL_CENTRE_OFF_MM = 250.0
NOMINAL_ROTATION_OFF_DEG = 8.0

TPOSE_FPS = 100.0
TPOSE_FRAMES = 30


def _rotation_about(axis: np.ndarray, angle_rad: float) -> np.ndarray:
    axis = axis / np.linalg.norm(axis)
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + np.sin(angle_rad) * k + (1.0 - np.cos(angle_rad)) * (k @ k)


def nominal_rig(truth: _core.Rig, seed: int = 1) -> _core.Rig:
    """The rig a user writes from a tape measure: each camera's centre NOMINAL_CENTRE_OFF_MM and its
    orientation NOMINAL_ROTATION_OFF_DEG off the truth, in random directions; the lenses are true."""
    rng = np.random.default_rng(seed)
    cameras = []
    for camera in truth.cameras:
        centre = np.asarray(camera.center, dtype=float)
        direction = rng.normal(size=3)
        centre = centre + NOMINAL_CENTRE_OFF_MM * direction / np.linalg.norm(direction)
        turn = _rotation_about(rng.normal(size=3), np.radians(NOMINAL_ROTATION_OFF_DEG))
        rotation = np.asarray(camera.rotation, dtype=float) @ turn.T  # cam_from_world, the world turned
        cameras.append(_core.Camera(camera.name, camera.model, rotation, -rotation @ centre))
    return _core.Rig(cameras)


def render_calibration_takes(folder: Path, cameras: int = 4, seed: int = 8) -> dict[str, Path]:
    """folder/wand, folder/lframe and folder/empty (sessions whose rig.toml is the nominal rig) and
    folder/truth_rig.toml. Returns the paths by name."""
    folder = Path(folder)
    truth = _core.ring_rig(cameras)
    nominal = nominal_rig(truth, seed)
    _, wand = _core.simulate_wand_session(truth, volume_half_size_mm=WAND_VOLUME_HALF_SIZE_MM,
                                          num_frames=WAND_FRAMES, wand_length_mm=WAND_MM, seed=seed)
    lframe = _core.lframe_markers(_core.LFrameSpec(marker_height_mm=LFRAME_MARKER_HEIGHT_MM))
    reflections = _core.SyntheticOptions(glints_per_camera=4, strobes_per_camera=1, hot_pixels_per_camera=6,
                                         seed=seed)
    takes = {
        "wand": (wand, _core.SyntheticOptions()),
        "lframe": (np.repeat(lframe[None], LFRAME_FRAMES, axis=0), _core.SyntheticOptions()),
        "empty": (np.full((EMPTY_FRAMES, 1, 3), np.nan), reflections),
    }
    paths = {}
    for name, (positions, options) in takes.items():
        take = folder / name
        _core.render_session(take, truth, positions, CALIBRATION_FPS, options)
        nominal.save(take / "rig.toml")  # what the user has before calibrating
        paths[name] = take
    truth.save(folder / "truth_rig.toml")
    paths["truth_rig"] = folder / "truth_rig.toml"
    return paths


def render_tpose_take(folder: Path, cameras: int = 4) -> Path:
    """The actor in the thesis' suit standing in a T-pose for TPOSE_FRAMES frames, seen by a ring of
    cameras that sees every marker: the take `irmocap teach` learns the actor from."""
    folder = Path(folder)
    pose = _core.SyntheticActor().pose("tpose", 0.0)
    positions = np.repeat(pose["markers_mm"][None], TPOSE_FRAMES, axis=0)
    _core.render_session(folder, _core.ring_rig(cameras), positions, TPOSE_FPS, marker_names=pose["labels"])
    return folder
