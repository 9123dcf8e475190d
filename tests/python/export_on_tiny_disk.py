"""Run inside a private mount namespace with a tiny tmpfs at argv[3] (see tiny_disk.py): a replayed
session exports onto the full disk with the module named by argv[1] (raw, trc or c3d); the pipeline
must keep running and the error must be reported. What each module then offers (RAW and C3D keep
the frames in memory for another path, argv[4]) is tried too. Prints one JSON line."""

import json
import sys
from pathlib import Path

import irmocap

kind, folder, tiny, elsewhere = sys.argv[1], Path(sys.argv[2]), Path(sys.argv[3]), Path(sys.argv[4])
if kind == "raw":
    export = irmocap.RawCapture()
elif kind == "trc":
    export = irmocap.TrajectoryExport(tiny / "take.trc", "trc", rate_hz=60.0)
else:
    export = irmocap.C3dExport(tiny / "take.c3d", rate_hz=60.0)
frames = 0
with irmocap.Session(source=f"replay:{folder / 'rec'}", models=folder / "models.toml", mocap=folder / "actor.mocap") as s:
    s.add_module(export)
    if kind == "raw":
        export.start(tiny / "take.raw", 30)
    for fc in s:
        frames += 1
finish_error = ""
if kind == "raw":
    export.wait(10.0)
else:
    try:
        export.finish()
    except irmocap.FileError as e:
        finish_error = str(e)
failed = export.status
files = sorted(p.name for p in tiny.iterdir())
if kind in ("raw", "c3d"):
    export.write_to(elsewhere)
    if kind == "raw":
        export.wait(10.0)
print(json.dumps({"frames": frames, "status": failed, "finish_error": finish_error, "files": files,
                  "after": export.status}))
