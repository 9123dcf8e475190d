"""Run inside a private mount namespace with a tiny tmpfs at argv[2] (see test_trajectory_export.py):
a session streams its skeleton to a TRC on the full disk; the pipeline keeps running and the
error names the partial file."""

import json
import sys
from pathlib import Path

import irmocap

folder, tiny = Path(sys.argv[1]), Path(sys.argv[2])
export = irmocap.TrajectoryExport(tiny / "take.trc", "trc", rate_hz=60.0)
frames = 0
with irmocap.Session(source=f"replay:{folder / 'rec'}", models=folder / "models.toml", mocap=folder / "actor.mocap") as s:
    s.add_module(export)
    for fc in s:
        frames += 1
error = ""
try:
    export.finish()
except irmocap.FileError as e:
    error = str(e)
print(json.dumps({"frames": frames, "status": export.status, "finish_error": error,
                  "files": sorted(p.name for p in tiny.iterdir())}))
