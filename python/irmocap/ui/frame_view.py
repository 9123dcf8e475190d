"""One sampled frame as the browser draws it: camera images with overlays, and the 3D scene.

Runs only for the frames the UI samples (at most its display rate), never per pipeline frame.
Everything the camera views draw is computed here in full-resolution pixels: blobs (merged ones
flagged), every 3D marker reprojected (ghost candidates flagged), the models' axes and the
skeleton's bones, so the overlay is the engine's result seen from each camera (the thesis' EOS
view with the MoCap overlay).
"""

from __future__ import annotations

import base64
import math

import numpy as np

from .. import _core
from ..skeleton_bones import BONE_CHILD, BONE_PARENT
from .png import downscale_max, encode_grey_png

AXIS_LENGTH_MM = 120.0
# Each actor's colour in the views, by its place among the session's actors (the first keeps the
# one actor's yellow); told apart on the dark background and from what else is drawn (blobs cyan,
# merged blobs magenta, markers green, orange and purple, models blue).
ACTOR_COLOURS = ("#ffe14f", "#ff6f61", "#2ec4b6", "#f4a6ff", "#d9a066", "#ffffff")


def actor_colour(index: int) -> str:
    return ACTOR_COLOURS[index % len(ACTOR_COLOURS)]


def actors_description(names: list[str]) -> list[dict]:
    """The hello's actors: name and colour each, in the session's order."""
    return [{"name": name, "colour": actor_colour(i)} for i, name in enumerate(names)]


def _finite_rows(points: np.ndarray, decimals: int = 1) -> list:
    """(N, k) float -> nested lists with None for NaN rows (JSON has no NaN). Vectorized: this
    runs for every sampled frame."""
    points = np.asarray(points, dtype=np.float64)
    if points.size == 0:
        return []
    points = points.reshape(len(points), -1)
    finite = np.isfinite(points).all(axis=1)
    rows = np.round(np.where(finite[:, None], points, 0.0), decimals).tolist()
    return [row if ok else None for row, ok in zip(rows, finite.tolist())]


def rig_description(rig: _core.Rig) -> list[dict]:
    """Per camera: name, image size, intrinsics, pose (the 3D view's camera glyphs) and mask (the
    camera views)."""
    cameras = []
    for c in range(len(rig)):
        cam = rig[c]
        model = cam.model
        cameras.append({
            "name": cam.name,
            "width": model.width,
            "height": model.height,
            "fx": model.fx,
            "fy": model.fy,
            "cx": model.cx,
            "cy": model.cy,
            "center_mm": np.asarray(cam.center).round(1).tolist(),
            "rotation": np.asarray(cam.rotation).round(6).tolist(),  # cam_from_world
            "mask": np.asarray(cam.mask).tolist(),  # [x0, y0, x1, y1] inclusive: static reflections detection ignores
        })
    return cameras


def image_scale_for(width: int, max_width: int) -> int:
    return max(1, math.ceil(width / max(1, max_width)))


IMAGE_FORMATS = ("jpg", "png")


def encode_camera_image(image: np.ndarray | None, factor: int, image_format: str = "jpg") -> str | None:
    """A data: URL of the downscaled image. JPEG (OpenCV, the GIL released) is the default: the
    sensor noise makes PNGs large; PNG (numpy + zlib) shows the exact pixels."""
    if image is None:
        return None
    small = downscale_max(np.asarray(image), factor)
    if image_format == "jpg":
        return "data:image/jpeg;base64," + base64.b64encode(_core.encode_grey_image(small, ".jpg", 80)).decode("ascii")
    if image_format == "png":
        return "data:image/png;base64," + base64.b64encode(encode_grey_png(small)).decode("ascii")
    raise ValueError(f"image format {image_format!r}: use one of {', '.join(IMAGE_FORMATS)}")


def _project(camera: _core.Camera, points_mm: np.ndarray) -> np.ndarray:
    if len(points_mm) == 0:
        return np.zeros((0, 2))
    return np.asarray(camera.project(np.asarray(points_mm, dtype=np.float64)))


def build_frame_view(fc: _core.FrameContext, rig: _core.Rig, max_image_width: int = 320,
                     with_images: bool = True, image_format: str = "jpg", newest_images: list | None = None) -> dict:
    """The JSON-ready dict of one frame (see static/app.js for how each field is drawn)."""
    recon = fc.reconstruction
    positions = np.asarray(recon["positions"]).reshape(-1, 3)
    status = np.asarray(recon["status"]).astype(int)
    models = fc.models
    skeleton = fc.skeleton
    fit = fc.skeleton_fit
    # Every actor's skeleton ({name: Skeleton}: one named "actor" for a session of one actor).
    skeletons = fc.skeletons
    fits = fc.skeleton_fits

    model_views = []
    for name, match in models.items():
        rotation, translation = match.world_from_model
        rotation = np.asarray(rotation)
        translation = np.asarray(translation)
        model_views.append({
            "name": name,
            "found": bool(match.found),
            "predicted": bool(match.predicted),
            "rms_mm": round(float(match.rms_mm), 2),
            "num_matched": int(match.num_matched),
            "rotation": rotation.round(5).tolist(),
            "translation_mm": translation.round(1).tolist(),
            "markers_mm": _finite_rows(np.asarray(match.marker_in_world)),
        })

    # The camera views draw every actor's bones and joints.
    actor_views, all_bones, all_joints, all_joint_names, bone_actor = [], [], [], [], []
    child, parent = BONE_CHILD, BONE_PARENT
    for name, actor_skeleton in skeletons.items():
        positions_mm = np.asarray(actor_skeleton.positions_mm)
        ok = np.isfinite(positions_mm[child]).all(axis=1) & np.isfinite(positions_mm[parent]).all(axis=1)
        all_bones.append(np.stack([positions_mm[child[ok]], positions_mm[parent[ok]]], axis=1))
        bone_actor += [len(actor_views)] * int(ok.sum())
        known = np.isfinite(positions_mm).all(axis=1)
        all_joints.append(positions_mm[known])
        all_joint_names += [n for n, k in zip(_core.JOINT_NAMES, known.tolist()) if k]
        actor_fit = fits.get(name)
        actor_views.append({
            "name": name,
            "joints": dict(zip(_core.JOINT_NAMES, _finite_rows(positions_mm))),
            "complete": bool(actor_skeleton.is_complete),
            "num_set": int(actor_skeleton.num_set),
            "status": actor_fit.status if actor_fit is not None else None,
        })
    bones_world = np.concatenate(all_bones) if all_bones else np.zeros((0, 2, 3))
    known_positions = np.concatenate(all_joints) if all_joints else np.zeros((0, 3))

    cameras = []
    images = fc.images if with_images else [None] * fc.num_cameras
    if with_images and newest_images is not None:  # camera nodes: an image now and then, the newest meanwhile
        images = [image if image is not None else newest_images[c] if c < len(newest_images) else None
                  for c, image in enumerate(images)]
    for c in range(fc.num_cameras):
        cam = rig[c]
        factor = image_scale_for(cam.model.width, max_image_width)
        blobs = fc.blobs(c)
        pixels = np.asarray(blobs["pixel"]).reshape(-1, 2)
        merged = np.asarray(blobs["merged"]).astype(bool)
        reprojected = _project(cam, positions)
        shown = np.isfinite(reprojected).all(axis=1)
        axes = []
        for view in model_views:
            if not view["found"] and not view["predicted"]:
                continue
            r = np.asarray(view["rotation"])
            origin = np.asarray(view["translation_mm"])
            ends = origin + AXIS_LENGTH_MM * r.T  # rows: the model's X, Y, Z axes in world
            px = _project(cam, np.vstack([origin, ends]))
            if np.all(np.isfinite(px)):
                axes.append({"model": view["name"], "found": view["found"], "pixels": px.round(1).tolist()})
        bones, bones_of = [], []
        if len(bones_world):
            px = _project(cam, bones_world.reshape(-1, 3)).reshape(-1, 2, 2)
            shown_bones = np.isfinite(px).all(axis=(1, 2))
            bones = np.round(px[shown_bones], 1).tolist()
            bones_of = np.asarray(bone_actor)[shown_bones].tolist()
        joint_px = []
        if all_joint_names:
            px = _project(cam, known_positions)
            ok = np.isfinite(px).all(axis=1).tolist()
            joint_px = [[n, *q] for n, q, k in zip(all_joint_names, np.round(px, 1).tolist(), ok) if k]
        cameras.append({
            "name": cam.name,
            "width": cam.model.width,
            "height": cam.model.height,
            "scale": factor,
            "image": encode_camera_image(images[c], factor, image_format) if with_images else None,
            "blobs": [[x, y, m] for (x, y), m in zip(np.round(pixels, 1).tolist(), merged.tolist())],
            "merged_blobs": int(merged.sum()),
            "reprojected": [[x, y, s] for (x, y), s in zip(np.round(reprojected[shown], 1).tolist(),
                                                          status[shown].tolist())],
            "axes": axes,
            "bones": bones,
            "bone_actor": bones_of,  # per bone: its actor's place in the frame's skeletons
            "joints": joint_px,
        })

    view = {
        "type": "frame",
        "index": int(fc.index),
        "cameras": cameras,
        "markers3d": [[*p, s] for p, s in zip(np.round(positions, 1).tolist(), status.tolist())],
        "ghosts": int(np.sum(status == _core.MARKER_AMBIGUOUS)),
        "models": model_views,
        "skeleton": None,  # the (first) actor's
        "skeletons": actor_views,  # every actor's, in the session's order
        "pipeline_ms": round(float(fc.pipeline_ms), 3),
        "timings_ms": {k: round(float(v), 3) for k, v in fc.timings_ms.items()},
        "events": [{"kind": k.name, "camera": cam, "message": msg} for k, cam, msg in fc.events],
    }
    if skeleton is not None:
        view["skeleton"] = {
            "joints": dict(zip(_core.JOINT_NAMES, _finite_rows(np.asarray(skeleton.positions_mm)))),
            "complete": bool(skeleton.is_complete),
            "num_set": int(skeleton.num_set),
            "status": fit.status if fit is not None else None,
        }
    return view
