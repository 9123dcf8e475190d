"""Runs inside a private network namespace (test_aravis_source.py starts it through
net_helpers.run_in_network_namespace): two Aravis fake GigE Vision cameras, a Session on them that
tracks and records (irmocap.Recording) for about 4 s, then the recorded folder replayed. Prints one
JSON line: a hash of every camera image as it was captured and as the replay delivers it, keyed by
the camera's mid-exposure timestamp."""

from __future__ import annotations

import hashlib
import json
import tempfile
import time
from pathlib import Path

import irmocap
from aravis_run import kill, start_camera, wait_for

SPEC = "aravis:cam0=CAM1,cam1=CAM2?fps=25&region=0,0,256,256&clock=shared&tolerance_ms=12"


def digest(image) -> str:
    return hashlib.sha256(image.tobytes()).hexdigest()


def images(fc) -> dict:
    """{'cam:t_ns': hash} of the cameras present in this frame set."""
    return {f"{c}:{int(fc.timestamps_ns[c])}": digest(fc.image(c))
            for c in range(fc.num_cameras) if fc.cameras_present[c]}


def main() -> None:
    import subprocess

    subprocess.run(["ip", "link", "set", "lo", "up"], check=True)
    subprocess.run(["ip", "addr", "add", "127.0.0.2/8", "dev", "lo"], check=True)
    scratch = tempfile.TemporaryDirectory(prefix="irmocap_aravis_")  # removed when the process ends
    work = Path(scratch.name)
    rig = work / "rig.toml"
    irmocap.thesis_rig(2, width=256, height=256).save(str(rig))
    cameras = [start_camera("127.0.0.1", "CAM1"), start_camera("127.0.0.2", "CAM2")]
    out: dict = {"captured": {}, "replayed": {}}
    try:
        out["discovered"] = wait_for({"CAM1", "CAM2"})
        recording = irmocap.Recording(work / "take", storage="png", queue_frames=16)
        options = irmocap.SourceOptions()
        options.pool_size = options.queue_size + 16 + 4  # the recorder holds pooled buffers (Recording's doc)
        session = irmocap.Session(source=SPEC, rig=str(rig), source_options=options)
        session.add_module(recording)
        end = time.monotonic() + 4.0
        for fc in session:
            out["captured"].update(images(fc))
            if time.monotonic() > end:
                break
        session.stop()
        out["status"] = recording.finish()
        session.close()
    finally:
        for camera in cameras:
            kill(camera)
    folder = work / "take"
    out["dropped_rows"] = max(0, len((folder / "dropped.csv").read_text().splitlines()) - 1) \
        if (folder / "dropped.csv").exists() else 0
    with irmocap.Session(source=f"replay:{folder}") as replay:
        out["replayed_frames"] = 0
        for fc in replay:
            out["replayed_frames"] += 1
            out["replayed"].update(images(fc))
    print("RESULT " + json.dumps(out))


if __name__ == "__main__":
    main()
