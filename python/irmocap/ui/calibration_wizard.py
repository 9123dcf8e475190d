"""The studio's calibration wizard: collect a wand wave from the running session, calibrate, save.

The session's blob detector already runs on every frame; while the wizard collects, the runner's
frame callback hands each frame's blobs here (pixel centroids, merged blobs left out: the same
input `irmocap calibrate wand` reads from a recorded folder). The page shows, per camera, how
many frames saw the wand and which of the nine image regions it has covered -- counted the way
the calibration report counts them (a region is covered from 3 samples on) -- so the person
waving knows where to go next. Calibrate runs irmocap.calibrate_wand off the event loop on the
collected frames and returns its quality report; Save writes the rig and the report beside it.

The rig that comes out is in the frame of one camera (the report says which) until
`irmocap calibrate floor` sets the floor; the running session keeps its own rig.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np

from .. import _core

# About the frames the CLI asks for ("wave the wand through the whole volume ... 300+ frames").
RECOMMENDED_FRAMES = 300
# A region counts as covered from this many samples on (wand_calibration.cc, the report's rule).
REGION_MIN_SAMPLES = 3
# Collection stops by itself here (about 80 s at 240 frames/s; the solve stays a few seconds).
MAX_FRAMES = 20000


class WandCollector:
    """Blobs of the frames seen while collecting, and the live coverage per camera. Thread-safe:
    add() runs on the session's callback thread, the rest on the server's."""

    def __init__(self, rig: _core.Rig, wand_length_mm: float) -> None:
        if not wand_length_mm >= 0:
            raise ValueError(f"the wand length must be >= 0 mm (0: a single marker), got {wand_length_mm}")
        self.names = [rig[c].name for c in range(len(rig))]
        self.intrinsics = [rig[c].model for c in range(len(rig))]
        self.sizes = [(m.width, m.height) for m in self.intrinsics]
        self.wand_length_mm = float(wand_length_mm)
        self.ends = 2 if wand_length_mm > 0 else 1
        self._lock = threading.Lock()
        self._frames: list[list[np.ndarray]] = []
        self._seen = np.zeros(len(rig), dtype=np.int64)  # frames in which the camera saw exactly `ends` blobs
        self._regions = np.zeros((len(rig), 9), dtype=np.int64)
        self._usable = 0  # frames seen by two or more cameras
        self.collecting = True
        self.started_s = time.monotonic()

    def add(self, fc: _core.FrameContext) -> None:
        if not self.collecting:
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
            if not self.collecting:
                return
            self._frames.append(per_camera)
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
            if len(self._frames) >= MAX_FRAMES:
                self.collecting = False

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
                "recommended_frames": RECOMMENDED_FRAMES,
                "max_frames": MAX_FRAMES,
                "wand_length_mm": self.wand_length_mm,
                "seconds": time.monotonic() - self.started_s,
                "cameras": cameras,
            }

    def recording(self) -> _core.WandRecording:
        with self._lock:
            frames = list(self._frames)
        if not frames:
            raise ValueError("no frames collected yet: start collecting and wave the wand through the volume")
        return _core.WandRecording(self.names, self.intrinsics, frames, self.wand_length_mm)


class CalibrationWizard:
    """One collection at a time and the last calibration result, for the server's /api/calibration."""

    def __init__(self, runner) -> None:
        self.runner = runner
        self.collector: WandCollector | None = None
        self.result: _core.WandCalibrationResult | None = None
        self.solving = False
        self.saved_path: Path | None = None

    def start(self, wand_length_mm: float) -> dict:
        if self.solving:
            raise ValueError("a calibration is being computed: wait for its report")
        collector = WandCollector(self.runner.rig, wand_length_mm)
        self.result = None
        self.saved_path = None
        self.collector = collector
        self.runner.set_frame_listener(collector.add)
        return self.status()

    def stop(self) -> dict:
        if self.collector is not None:
            self.collector.stop()
        self.runner.set_frame_listener(None)
        return self.status()

    def clear(self) -> dict:
        self.stop()
        self.collector = None
        self.result = None
        self.saved_path = None
        return self.status()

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

    def save(self, path: Path, overwrite: bool) -> dict:
        if self.result is None:
            raise ValueError("no calibration to save: collect, then calibrate")
        if not self.result.ok:
            raise ValueError("the calibration failed; it cannot be saved: " + "; ".join(self.result.report.reasons))
        if path.suffix != ".toml":
            path = path.with_name(path.name + ".toml")
        if path.exists() and not overwrite:
            raise FileExistsError(str(path))
        path.parent.mkdir(parents=True, exist_ok=True)
        self.result.rig.save(path)
        self.result.report.save(path)
        self.saved_path = path
        return self.status()

    def status(self) -> dict:
        import json

        report = None
        if self.result is not None:
            report = json.loads(self.result.report.to_json())
            report["ok"] = self.result.ok
            report["reference_camera"] = self.runner.rig[self.result.reference].name
        return {
            "collection": self.collector.status() if self.collector is not None else None,
            "solving": self.solving,
            "report": report,
            "saved": str(self.saved_path) if self.saved_path else None,
        }

    def coverage_png(self) -> bytes:
        if self.result is None:
            raise ValueError("no calibration report yet")
        return self.result.report.coverage_png()
