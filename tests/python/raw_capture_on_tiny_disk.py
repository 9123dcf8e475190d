"""Run inside a private mount namespace with a tiny tmpfs at argv[2] (see test_raw_capture.py):
a session captures RAW records onto the full disk, and must keep running, report the error and
keep the records for another path (argv[3])."""

import json
import sys
from pathlib import Path

import irmocap

folder, tiny, elsewhere = (Path(a) for a in sys.argv[1:4])
capture = irmocap.RawCapture()
frames = 0
with irmocap.Session(source=f"replay:{folder / 'rec'}", models=folder / "models.toml", mocap=folder / "actor.mocap") as s:
    s.add_module(capture)
    capture.start(tiny / "take.raw", 30)
    for fc in s:
        frames += 1
capture.wait(10.0)
failed = capture.status
capture.write_to(elsewhere)
capture.wait(10.0)
print(json.dumps({"frames": frames, "failed": failed, "after": capture.status,
                  "tiny_files": sorted(p.name for p in tiny.iterdir())}))
