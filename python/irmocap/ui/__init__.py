"""The studio: ``irmocap ui``, a local web UI on a running session (SYSTEM.md §8).

What the cameras see with the engine's results over it (blobs, reprojected markers, ghosts,
merged blobs, model axes, the skeleton), a 3D view (three.js), the MoCap panel that tunes the
running fitter live (the thesis' MoCap window), and the session bar (transport, rates, timings,
drops, camera health, events). The pipeline runs at full rate in C++; the UI samples it.
"""

from .background import BackgroundStudio
from .runner import SessionRunner, SessionSpec, check_session_folder
from .server import StudioServer, serve

__all__ = ["BackgroundStudio", "SessionRunner", "SessionSpec", "StudioServer", "check_session_folder", "serve"]
