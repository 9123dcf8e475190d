"""Run inside a private mount namespace with a tiny tmpfs at argv[2] (see test_c3d_export.py): a
session's C3D export fails on the full disk, the pipeline ran every frame, and the frames kept in
memory are then written to argv[3]."""

import json
import sys
from pathlib import Path

import irmocap

folder, tiny, elsewhere = Path(sys.argv[1]), Path(sys.argv[2]), Path(sys.argv[3])
export = irmocap.C3dExport(tiny / "take.c3d", rate_hz=60.0)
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
files = sorted(p.name for p in tiny.iterdir())
export.write_to(elsewhere)
print(json.dumps({"frames": frames, "finish_error": error, "files": files, "status_after_retry": export.status}))
