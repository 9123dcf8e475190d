"""The studio's calibration wizard: mask static reflections, collect a wand wave from the running
session, calibrate, set the floor with an L-frame, save.

The session's blob detector already runs on every frame; while the wizard collects, the runner's
frame callback hands each frame's blobs here (pixel centroids, merged blobs left out: the same
input `irmocap calibrate wand` reads from a recorded folder). The page shows, per camera, how
many frames saw the wand and which of the nine image regions it has covered -- counted the way
the calibration report counts them (covered from COVERED_REGION_MIN_SAMPLES samples on) -- so the
person waving knows where to go next. A replayed take is collected frame by frame: a looping replay
delivers its frames again, and each frame index counts once (the collection ends by itself once every
frame of the take is in). Calibrate is offered once every camera saw the wand in as many frames as
the calibration needs (WandCalibrationOptions.min_frames_per_camera); it runs irmocap.calibrate_wand
off the event loop on the collected frames, in frame order, and returns its quality report; Save
writes the rig and the report beside it.

The rig that comes out of the wand is in the frame of one camera (the report says which). The
floor step then collects a still L-frame (three markers: corner, X end, Y end) the same way and
puts the rig into the room frame (irmocap.reference_from_lframe, what `irmocap calibrate floor`
does): on the rig just calibrated, or without one on the session's own rig (a recorded L-frame
replayed with `irmocap ui <lframe> --rig rig.toml`). The running session keeps its own rig until
the saved one is put to use (Save with "use it in this session": the session is reopened on it).
The masks learnt in the first step (mask_collector.py) go into whatever rig is saved: the wand's,
the floored one, or, with neither, the session's own.
"""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import numpy as np

from .. import _core
from .mask_collector import MaskCollector

# About the frames the CLI asks for ("wave the wand through the whole volume ... 300+ frames").
RECOMMENDED_FRAMES = 300
# A region counts as covered from this many samples on (the calibration report's own rule).
REGION_MIN_SAMPLES = _core.COVERED_REGION_MIN_SAMPLES
# Collection stops by itself here (about 80 s at 240 frames/s; the solve stays a few seconds).
MAX_FRAMES = 20000
# Fewer frames than this for a camera and the calibration fails naming it: Calibrate waits for them.
MIN_FRAMES_PER_CAMERA = _core.WandCalibrationOptions().min_frames_per_camera


class BlobCollector:
    """Blobs of the frames seen while collecting, and the live coverage per camera of the frames in
    which a camera saw exactly `ends` blobs. Thread-safe: add() runs on the session's callback
    thread, the rest on the server's.

    `take_frames`: the number of frames of a replayed take (the session's frame_count). Its frames
    are kept by frame index, so that a looping replay (or a seek back) does not count a frame
    twice; once every frame is in, the collection stops. Live frames (None) are all new."""

    def __init__(self, rig: _core.Rig, ends: int, take_frames: int | None = None) -> None:
        self.names = [rig[c].name for c in range(len(rig))]
        self.intrinsics = [rig[c].model for c in range(len(rig))]
        self.sizes = [(m.width, m.height) for m in self.intrinsics]
        self.ends = ends
        self.take_frames = take_frames
        self._lock = threading.Lock()
        self._frames: dict[int, list[np.ndarray]] = {}  # frame index (live: arrival number) -> blobs per camera
        self._arrivals = 0
        self._repeats = 0  # frames of the take delivered again (a looping replay), not counted
        self._seen = np.zeros(len(rig), dtype=np.int64)  # frames in which the camera saw exactly `ends` blobs
        self._regions = np.zeros((len(rig), 9), dtype=np.int64)
        self._usable = 0  # frames seen by two or more cameras
        self.collecting = True
        self.started_s = time.monotonic()

    def add(self, fc: _core.FrameContext) -> None:
        if not self.collecting:
            return
        with self._lock:
            key = fc.index if self.take_frames is not None else self._arrivals
            self._arrivals += 1
            if key in self._frames:
                self._repeats += 1
                return
        per_camera: list[np.ndarray] = []
        seeing = 0
        for c in range(len(self.names)):
            blobs = fc.blobs(c)
            pixels = np.asarray(blobs["pixel"], dtype=np.float64).reshape(-1, 2)
            pixels = pixels[~np.asarray(blobs["merged"]).astype(bool)]
            per_camera.append(pixels)
            seeing += len(pixels) == self.ends
        with self._lock:
            if not self.collecting or key in self._frames:
                return
            self._frames[key] = per_camera
            for c, pixels in enumerate(per_camera):
                if len(pixels) != self.ends:
                    continue
                self._seen[c] += 1
                if seeing >= 2:
                    width, height = self.sizes[c]
                    col = np.clip((3 * pixels[:, 0] / width).astype(int), 0, 2)
                    row = np.clip((3 * pixels[:, 1] / height).astype(int), 0, 2)
                    np.add.at(self._regions[c], row * 3 + col, 1)
            self._usable += seeing >= 2
            if len(self._frames) >= MAX_FRAMES or self._whole_take():
                self.collecting = False

    def _whole_take(self) -> bool:
        return self.take_frames is not None and len(self._frames) >= self.take_frames

    def stop(self) -> None:
        with self._lock:
            self.collecting = False

    def status(self) -> dict:
        with self._lock:
            cameras = [{
                "name": name,
                "frames_seen": int(self._seen[c]),
                "regions": self._regions[c].tolist(),
                "regions_covered": int((self._regions[c] >= REGION_MIN_SAMPLES).sum()),
            } for c, name in enumerate(self.names)]
            return {
                "collecting": self.collecting,
                "frames": len(self._frames),
                "usable_frames": self._usable,
                "take_frames": self.take_frames,  # a replayed take's length (None: live)
                "whole_take": self._whole_take(),  # every frame of the take is in
                "repeated_frames": self._repeats,
                "recommended_frames": RECOMMENDED_FRAMES,
                "max_frames": MAX_FRAMES,
                "seconds": time.monotonic() - self.started_s,
                "cameras": cameras,
                "region_min_samples": REGION_MIN_SAMPLES,  # a region's count from here on is covered
            }

    def frames(self) -> list[list[np.ndarray]]:
        """The collected frames in frame order (live: in arrival order)."""
        with self._lock:
            return [self._frames[key] for key in sorted(self._frames)]


class WandCollector(BlobCollector):
    """A wand of known length (two blobs per camera) or a single marker (wand_length_mm = 0)."""

    def __init__(self, rig: _core.Rig, wand_length_mm: float, take_frames: int | None = None) -> None:
        if not wand_length_mm >= 0:
            raise ValueError(f"the wand length must be >= 0 mm (0: a single marker), got {wand_length_mm}")
        super().__init__(rig, 2 if wand_length_mm > 0 else 1, take_frames)
        self.wand_length_mm = float(wand_length_mm)

    def status(self) -> dict:
        status = super().status()
        waiting_for = _waiting_for(status, self.wand_length_mm)
        return {**status, "wand_length_mm": self.wand_length_mm, "min_frames_per_camera": MIN_FRAMES_PER_CAMERA,
                "ready": waiting_for is None, "waiting_for": waiting_for}

    def recording(self) -> _core.WandRecording:
        frames = self.frames()
        if not frames:
            raise ValueError("no frames collected yet: start collecting and wave the wand through the volume")
        return _core.WandRecording(self.names, self.intrinsics, frames, self.wand_length_mm)


def _waiting_for(status: dict, wand_length_mm: float) -> str | None:
    """What the collection still lacks before calibrating can succeed (None: enough frames)."""
    what = "the marker" if wand_length_mm == 0 else "the wand"
    if status["frames"] == 0:
        return f"no frames yet: play the session and wave {what} through the volume"
    short = [c for c in status["cameras"] if c["frames_seen"] < MIN_FRAMES_PER_CAMERA]
    if short:
        listed = ", ".join(f"{c['name']} {c['frames_seen']}" for c in short)
        return (f"each camera must see {what} in {MIN_FRAMES_PER_CAMERA} frames to calibrate; so far {listed}"
                + (" (the whole take is in: record a longer wave)" if status["whole_take"] else ""))
    if status["usable_frames"] < MIN_FRAMES_PER_CAMERA:
        return (f"{status['usable_frames']} frames show {what} in two or more cameras: calibrating needs "
                f"{MIN_FRAMES_PER_CAMERA}")
    return None


class CalibrationWizard:
    """One collection at a time and the last calibration result, for the server's /api/calibration."""

    def __init__(self, runner) -> None:
        self.runner = runner
        self.collector: WandCollector | None = None
        self.result: _core.WandCalibrationResult | None = None
        self.solving = False
        self.saved_path: Path | None = None
        self.in_use_path: Path | None = None  # the saved rig the session was switched to
        # The floor step: a still L-frame collected like the wand, then the rig in the room frame.
        self.floor_collector: BlobCollector | None = None
        self.floor_spec: _core.LFrameSpec | None = None
        self.floor: _core.ReferenceFrameResult | None = None
        self.floored_rig: _core.Rig | None = None
        self.mask_collector: MaskCollector | None = None

    # --- the mask step ----------------------------------------------------------------------------
    def mask_start(self) -> dict:
        if self.solving:
            raise ValueError("a calibration is being computed: wait for its report")
        self.stop()
        self.saved_path = None
        self.mask_collector = MaskCollector(self.runner.rig)
        self.runner.set_frame_listener(self.mask_collector.add)
        return self.status()

    def mask_clear(self) -> dict:
        if self.mask_collector is not None:
            self.mask_collector.stop()
            self.runner.set_frame_listener(None)
        self.mask_collector = None
        return self.status()

    def _masked(self, rig: _core.Rig) -> _core.Rig:
        collector = self.mask_collector
        return collector.apply_to(rig) if collector is not None and collector.result is not None else rig

    def start(self, wand_length_mm: float) -> dict:
        if self.solving:
            raise ValueError("a calibration is being computed: wait for its report")
        collector = WandCollector(self.runner.rig, wand_length_mm, self.runner.frame_count)
        self.stop()
        self.result = None
        self.saved_path = None
        self._forget_floor()
        self.collector = collector
        self.runner.set_frame_listener(collector.add)
        return self.status()

    def stop(self) -> dict:
        for collector in (self.collector, self.floor_collector, self.mask_collector):
            if collector is not None:
                collector.stop()
        self.runner.set_frame_listener(None)
        return self.status()

    def clear(self) -> dict:
        self.stop()
        self.collector = None
        self.result = None
        self.saved_path = None
        self._forget_floor()
        return self.status()

    def _forget_floor(self) -> None:
        self.floor_collector = None
        self.floor = None
        self.floored_rig = None

    # --- the floor step ---------------------------------------------------------------------------
    def floor_start(self, x_leg_mm: float, y_leg_mm: float, marker_height_mm: float) -> dict:
        if self.solving:
            raise ValueError("a calibration is being computed: wait for its report")
        if self.result is not None and not self.result.ok:
            raise ValueError("the wand calibration failed: collect the wand again before setting the floor")
        spec = _core.LFrameSpec(x_leg_mm, y_leg_mm, marker_height_mm)  # ValueError for bad legs
        self.stop()
        self.floor_spec = spec
        self.floor = None
        self.floored_rig = None
        self.saved_path = None
        self.floor_collector = BlobCollector(self.runner.rig, 3, self.runner.frame_count)
        self.runner.set_frame_listener(self.floor_collector.add)
        return self.status()

    def floor_set(self) -> dict:
        """Blocking (run in an executor): the rig into the room frame from the collected L-frame."""
        if self.floor_collector is None:
            raise ValueError("no L-frame collected: lay the L-frame in the volume and collect it first")
        self.stop()
        frames = self.floor_collector.frames()
        if not frames:
            raise ValueError("no L-frame frames collected yet: collect while the session runs")
        rig = self._base_rig()
        # Without a wand length (single marker) the scale comes from the L-frame's legs.
        scale = self.result is not None and self.collector is not None and self.collector.wand_length_mm == 0
        self.floor = _core.reference_from_lframe(rig, frames, self.floor_spec, scale)
        self.floored_rig = self.floor.apply(rig) if self.floor.ok else None
        return self.status()

    def _base_rig(self) -> _core.Rig:
        """The rig the floor step aligns: the one just calibrated, else the session's."""
        return self.result.rig if self.result is not None else self.runner.rig

    def calibrate(self) -> dict:
        """Blocking (the server runs it in an executor): stops collecting and solves."""
        if self.collector is None:
            raise ValueError("nothing collected: start collecting first")
        if self.solving:
            raise ValueError("a calibration is being computed already")
        self.stop()
        recording = self.collector.recording()
        self.solving = True
        try:
            self.result = _core.calibrate_wand(recording)
        finally:
            self.solving = False
        return self.status()

    def save(self, path: Path, overwrite: bool, use: bool = False) -> dict:
        """The floored rig if the floor is set, else the wand calibration's rig; the wand
        calibration's report beside it. With `use`, the running session goes on with the saved rig
        (SessionRunner.use_rig); the wizard's results stay for another save."""
        has_mask = self.mask_collector is not None and self.mask_collector.result is not None
        if self.result is None and self.floored_rig is None and not has_mask:
            raise ValueError("no calibration to save: collect, then calibrate (or set the floor, or learn a mask)")
        if self.result is not None and not self.result.ok and self.floored_rig is None and not has_mask:
            raise ValueError("the calibration failed; it cannot be saved: " + "; ".join(self.result.report.reasons))
        if path.suffix != ".toml":
            path = path.with_name(path.name + ".toml")
        if path.exists() and not overwrite:
            raise FileExistsError(str(path))
        if use:
            self.runner.refuse_while_writing("use the new rig")  # before anything is written
        path.parent.mkdir(parents=True, exist_ok=True)
        calibrated = self.result is not None and self.result.ok
        if self.floored_rig is not None:
            rig = self.floored_rig
        elif calibrated:
            rig = self.result.rig
        else:
            rig = self.runner.rig  # a mask alone: the session's rig with it
        self._masked(rig).save(path)
        if calibrated:
            self.result.report.save(path)
        self.saved_path = path
        if use:
            self.runner.use_rig(path)
            self.in_use_path = path
        return self.status()

    def status(self) -> dict:
        report = None
        if self.result is not None:
            report = json.loads(self.result.report.to_json())
            report["ok"] = self.result.ok
            report["reference_camera"] = self.runner.rig[self.result.reference].name
            # The page's coverage picture and table both count a region as covered from here on.
            report["region_min_samples"] = REGION_MIN_SAMPLES
        floor = None
        if self.floor_collector is not None:
            floor = {"collection": self.floor_collector.status(), "result": None,
                     "on": "the calibrated rig" if self.result is not None else "the session's rig"}
            if self.floor is not None:
                f = self.floor
                floor["result"] = {"ok": f.ok, "reasons": list(f.reasons), "x_leg_mm": f.x_leg_mm * f.scale,
                                   "y_leg_mm": f.y_leg_mm * f.scale, "corner_angle_deg": f.corner_angle_deg,
                                   "scale": f.scale}
        return {
            "mask": self.mask_collector.status() if self.mask_collector is not None else None,
            "collection": self.collector.status() if self.collector is not None else None,
            "solving": self.solving,
            "report": report,
            "floor": floor,
            "saved": str(self.saved_path) if self.saved_path else None,
            "in_use": str(self.in_use_path) if self.in_use_path else None,  # the session runs on it
        }

    def coverage_png(self) -> bytes:
        if self.result is None:
            raise ValueError("no calibration report yet")
        return self.result.report.coverage_png()
