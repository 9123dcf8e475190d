"""The calibration wizard's first step: mask static reflections (issue 15, item 4).

With the volume empty, the collector hands the running session's camera images to an
irmocap.RigMaskLearner (what `irmocap mask` runs on a recorded folder) for MASK_FRAMES frames,
then learns each camera's static bright regions: shiny surfaces, other cameras' strobe rings,
hot pixels. The masks go into the rig the wizard saves; with "use it in this session" the
detector ignores them from the next frame on, and the camera views draw them.
"""

from __future__ import annotations

import threading

from .. import _core

# About 1 s at 100 frames/s: plenty for static regions (a pixel must be bright in half of them).
MASK_FRAMES = 100
MIN_EMPTY_FRAMES = 25


class MaskCollector:
    """Feeds frames to the learner on the session's callback thread until MASK_FRAMES, then
    learns. Thread-safe: add() runs on the callback thread, status() on the server's."""

    def __init__(self, rig: _core.Rig, threshold: int = _core.BlobDetectorOptions().threshold,
                 frames: int = MASK_FRAMES) -> None:
        self.names = [rig[c].name for c in range(len(rig))]
        self.target_frames = int(frames)
        self._learner = _core.RigMaskLearner(rig, _core.StaticMaskOptions(threshold=threshold))
        self._lock = threading.Lock()
        self.collecting = True
        self.result: _core.SessionMask | None = None
        self.error: str | None = None

    def add(self, fc: _core.FrameContext) -> None:
        with self._lock:
            if not self.collecting:
                return
            self._learner.add([fc.image(c) for c in range(len(self.names))])
            if self._learner.frames >= self.target_frames:
                self._finish()

    def stop(self) -> None:
        """Learns from what was collected so far (if anything)."""
        with self._lock:
            if self.collecting and self._learner.frames > 0:
                self._finish()
            self.collecting = False

    def _finish(self) -> None:
        self.collecting = False
        try:
            self.result = self._learner.finish(MIN_EMPTY_FRAMES)
        except ValueError as error:
            self.error = str(error)

    def status(self) -> dict:
        with self._lock:
            cameras = None
            if self.result is not None:
                rig = self.result.rig
                cameras = [{
                    "name": rig[c].name,
                    "regions": int(r.static_regions),
                    "rectangles": len(rig[c].mask),
                    "masked_pixels": int(rig[c].masked_pixels),
                    "percent": round(100.0 * rig[c].masked_pixels / (rig[c].model.width * rig[c].model.height), 2),
                    "moving_spots": int(r.moving_spots),
                } for c, r in enumerate(self.result.cameras)]
            return {
                "collecting": self.collecting,
                "frames": int(self._learner.frames),
                "target_frames": self.target_frames,
                "empty_frames": int(self.result.empty_frames) if self.result is not None else None,
                "cameras": cameras,
                "error": self.error,
            }

    def apply_to(self, rig: _core.Rig) -> _core.Rig:
        """`rig` with the learnt masks (cameras matched by name)."""
        if self.result is None:
            raise ValueError("no mask learnt: " + (self.error or "learn it with the volume empty first"))
        return self.result.apply_to(rig)
