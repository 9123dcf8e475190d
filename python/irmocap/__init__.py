"""irmocap: real-time marker-based optical motion capture.

The engine is C++ (``irmocap._core``); this package re-exports it and adds what is better in
Python: the simulator helpers (:mod:`irmocap.simulate`), the built-in sample data
(:mod:`irmocap.sample_data`) and the demo (``python -m irmocap.demo``).
"""

from ._core import (
    MARKER_AMBIGUOUS,
    MARKER_CONFIRMED,
    BlobDetector,
    BlobDetectorOptions,
    Camera,
    CameraModel,
    EventKind,
    FileError,
    FrameContext,
    ImageFilterOptions,
    Module,
    Reconstructor,
    ReconstructorOptions,
    Rig,
    Session,
    SourceOptions,
    SyntheticOptions,
    __version__,
    render_frame,
    render_session,
    thesis_rig,
    triangulate,
)

__all__ = [
    "MARKER_AMBIGUOUS",
    "MARKER_CONFIRMED",
    "BlobDetector",
    "BlobDetectorOptions",
    "Camera",
    "CameraModel",
    "EventKind",
    "FileError",
    "FrameContext",
    "ImageFilterOptions",
    "Module",
    "Reconstructor",
    "ReconstructorOptions",
    "Rig",
    "Session",
    "SourceOptions",
    "SyntheticOptions",
    "__version__",
    "render_frame",
    "render_session",
    "thesis_rig",
    "triangulate",
]
