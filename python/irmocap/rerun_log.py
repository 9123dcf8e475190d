"""A session as a Rerun recording (.rrd), for people who inspect data in the Rerun viewer.

Optional: needs rerun-sdk (``pip install 'irmocap[rerun]'``). ``irmocap replay --rerun out.rrd``
uses it; from Python::

    with irmocap.Session(source="replay:rec/", models="models.toml", mocap="actor.mocap") as s, \\
            RerunLog("take.rrd", s.rig) as log:
        for fc in s:
            log.add(fc)

What is logged (world Z up, millimetres; two timelines: ``frame`` = the session's frame index
and ``capture_time`` = camera 0's mid-exposure time):

* ``world/cameras/<name>`` (static): the camera's pose and pinhole (OpenCV axes);
  ``world/cameras/<name>/blobs``: the detected blobs in its image (merged ones magenta);
  ``world/cameras/<name>/image`` with ``images=True`` (grey, full resolution, large files).
* ``world/markers``: every 3D marker, confirmed green, ambiguous (ghost candidates) orange.
* ``world/models/<name>/axes`` and ``.../markers``: each found rigid model's axes and markers.
* ``world/skeleton/joints`` (labelled with the H-Anim names) and ``world/skeleton/bones``.
* ``stats/pipeline_ms``: the pipeline's time per frame.

The file is written as ``<out>.partial`` and renamed by close(); a session that fails leaves no
file under the final name (the partial one is removed).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from . import _core
from .skeleton_bones import BONE_CHILD, BONE_PARENT

INSTALL_HINT = "pip install 'irmocap[rerun]' (or: pip install rerun-sdk)"
AXIS_LENGTH_MM = 150.0
MARKER_RADIUS_MM = 8.0
JOINT_RADIUS_MM = 14.0
CONFIRMED_RGB = (93, 255, 122)
AMBIGUOUS_RGB = (255, 176, 32)
BLOB_RGB = (57, 208, 255)
MERGED_RGB = (255, 79, 216)


def import_rerun():
    """The rerun module, or an ImportError that says how to install it."""
    try:
        import rerun
    except ImportError as error:
        raise ImportError(f"writing a Rerun recording needs rerun-sdk, which is not installed: {INSTALL_HINT}") \
            from error
    return rerun


class RerunLog:
    """Writes the frames given to add() into an .rrd file (see the module's docstring)."""

    def __init__(self, path: str | os.PathLike, rig: _core.Rig, *, images: bool = False, overwrite: bool = False,
                 application_id: str = "irmocap") -> None:
        rr = import_rerun()
        self._rr = rr
        self.path = Path(path)
        if self.path.suffix != ".rrd":
            raise ValueError(f"{self.path}: a Rerun recording's name ends in .rrd")
        if self.path.exists() and not overwrite:
            raise FileExistsError(f"{self.path} exists: choose another name or allow overwriting")
        if not self.path.parent.is_dir():
            raise FileNotFoundError(f"{self.path.parent} does not exist: create the folder first")
        self.partial = self.path.with_name(self.path.name + ".partial")
        self.images = images
        self.frames = 0
        self._closed = False
        self._names = [rig[c].name for c in range(len(rig))]
        self._stream = rr.RecordingStream(application_id)
        self._stream.save(str(self.partial))
        try:
            self._log_rig(rig)
        except BaseException:
            self.discard()
            raise

    def _log_rig(self, rig: _core.Rig) -> None:
        rr, log = self._rr, self._stream.log
        log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        for c in range(len(rig)):
            camera = rig[c]
            model = camera.model
            rotation = np.asarray(camera.rotation)  # cam_from_world: its transpose places the camera
            log(f"world/cameras/{camera.name}",
                rr.Transform3D(translation=np.asarray(camera.center), mat3x3=rotation.T), static=True)
            log(f"world/cameras/{camera.name}",
                rr.Pinhole(focal_length=[model.fx, model.fy], principal_point=[model.cx, model.cy],
                           width=model.width, height=model.height, camera_xyz=rr.ViewCoordinates.RDF,
                           image_plane_distance=300.0), static=True)

    def add(self, fc: _core.FrameContext) -> None:
        """Logs one frame (call it in frame order)."""
        rr, stream = self._rr, self._stream
        log = stream.log
        stream.set_time("frame", sequence=int(fc.index))
        t_ns = np.asarray(fc.timestamps_ns)
        if t_ns.size:
            stream.set_time("capture_time", timestamp=np.datetime64(int(t_ns[0]), "ns"))

        recon = fc.reconstruction
        positions = np.asarray(recon["positions"], dtype=np.float64).reshape(-1, 3)
        confirmed = np.asarray(recon["status"]).astype(int) == int(_core.MARKER_CONFIRMED)
        colors = np.where(confirmed[:, None], CONFIRMED_RGB, AMBIGUOUS_RGB).astype(np.uint8)
        log("world/markers", rr.Points3D(positions, colors=colors, radii=MARKER_RADIUS_MM))

        present = fc.cameras_present
        images = fc.images if self.images else None
        for c, name in enumerate(self._names):
            if not present[c]:
                log(f"world/cameras/{name}/blobs", rr.Clear(recursive=False))
                continue
            blobs = fc.blobs(c)
            pixels = np.asarray(blobs["pixel"], dtype=np.float64).reshape(-1, 2)
            merged = np.asarray(blobs["merged"]).astype(bool)
            log(f"world/cameras/{name}/blobs",
                rr.Points2D(pixels, colors=np.where(merged[:, None], MERGED_RGB, BLOB_RGB).astype(np.uint8),
                            radii=3.0))
            if images is not None and images[c] is not None:
                log(f"world/cameras/{name}/image", rr.Image(np.asarray(images[c]), color_model="L"))

        for name, match in fc.models.items():
            if not match.found:
                log(f"world/models/{name}", rr.Clear(recursive=True))
                continue
            rotation, translation = (np.asarray(v, dtype=np.float64) for v in match.world_from_model)
            log(f"world/models/{name}/axes",
                rr.Arrows3D(origins=np.repeat(translation[None], 3, axis=0), vectors=AXIS_LENGTH_MM * rotation.T,
                            colors=[(255, 80, 80), (80, 255, 80), (80, 144, 255)]))
            markers = np.asarray(match.marker_in_world, dtype=np.float64).reshape(-1, 3)
            log(f"world/models/{name}/markers",
                rr.Points3D(markers[np.isfinite(markers).all(axis=1)], colors=(79, 179, 255),
                            radii=MARKER_RADIUS_MM))

        skeleton = fc.skeleton
        if skeleton is not None:
            joints = np.asarray(skeleton.positions_mm, dtype=np.float64)
            known = np.isfinite(joints).all(axis=1)
            log("world/skeleton/joints",
                rr.Points3D(joints[known], radii=JOINT_RADIUS_MM, colors=(255, 225, 79),
                            labels=[n for n, k in zip(_core.JOINT_NAMES, known.tolist()) if k]))
            bone = known[BONE_CHILD] & known[BONE_PARENT]
            log("world/skeleton/bones",
                rr.LineStrips3D(np.stack([joints[BONE_CHILD[bone]], joints[BONE_PARENT[bone]]], axis=1),
                                colors=(255, 255, 255)))
        log("stats/pipeline_ms", rr.Scalars(float(fc.pipeline_ms)))
        self.frames += 1

    def close(self) -> Path:
        """Flushes the file and gives it its final name; returns the path."""
        if self._closed:
            return self.path
        self._closed = True
        self._stream.flush()
        self._stream.disconnect()
        os.replace(self.partial, self.path)
        return self.path

    def discard(self) -> None:
        """Stops writing and removes the partial file (a failed session)."""
        if self._closed:
            return
        self._closed = True
        try:
            self._stream.disconnect()
        finally:
            self.partial.unlink(missing_ok=True)

    def __enter__(self) -> "RerunLog":
        return self

    def __exit__(self, kind, value, traceback) -> None:
        if kind is None:
            self.close()
        else:
            self.discard()
