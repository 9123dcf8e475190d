"""Runs inside a private network namespace (test_aravis_source.py starts it through
net_helpers.run_in_network_namespace): two Aravis fake GigE Vision cameras on 127.0.0.1 and
127.0.0.2, a Session on them through the real GigE Vision protocol, a killed camera under
both loss policies, and `irmocap cameras` with and without cameras. Prints one JSON line."""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import irmocap

FAKE = "arv-fake-gv-camera-0.8"
SPEC = "aravis:cam0=CAM1,cam1=CAM2?fps=25&region=0,0,256,256&clock=shared&tolerance_ms=12&loss_timeout_ms=150"


def start_camera(address: str, serial: str) -> subprocess.Popen:
    # Real-time priority where allowed: the fake stamps a frame when its process wakes for it,
    # and a real camera's timing is not starved by a busy host either.
    realtime = subprocess.run(["chrt", "-f", "20", "true"], capture_output=True).returncode == 0
    command = (["chrt", "-f", "20"] if realtime else []) + [FAKE, "-i", address, "-s", serial]
    return subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def kill(camera: subprocess.Popen) -> None:
    camera.kill()
    camera.wait()


def wait_for(serials: set[str], timeout_s: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if serials <= {c.serial for c in irmocap.list_aravis_cameras()}:
            return True
        time.sleep(0.1)
    return False


def cli(*args: str) -> dict:
    run = subprocess.run([sys.executable, "-c", "from irmocap.cli import main; main()", *args],
                         capture_output=True, text=True, timeout=60)
    return {"returncode": run.returncode, "stdout": run.stdout, "stderr": run.stderr}


def pattern_ok(image, frame_id: int) -> bool:
    """The fake camera's test pattern: pixel (x, y) = (x + y + frame id) % 255."""
    import numpy as np
    h, w = image.shape
    want = (np.add.outer(np.arange(h), np.arange(w)) + frame_id) % 255
    return bool((image == want.astype(np.uint8)).all())


def grab(session, seconds: float, out: dict, key: str) -> None:
    """Iterates for `seconds`, recording what the frames say under out[key]."""
    record = out.setdefault(key, {"frames": 0, "complete": 0, "pattern_ok": 0, "pattern_bad": 0, "max_spread_ns": 0,
                                  "missing_cam1_image_none": 0, "missing_cam1": 0, "dropped_events": 0,
                                  "timestamps_increase": True})
    end = time.monotonic() + seconds
    last = [0, 0]
    for fc in session:
        record["frames"] += 1
        present = fc.cameras_present
        ts = fc.timestamps_ns
        ids = fc.device_frame_ids
        for c in range(2):
            if present[c]:
                if ts[c] <= last[c]:
                    record["timestamps_increase"] = False
                last[c] = int(ts[c])
                if record["frames"] % 5 == 0:
                    ok = pattern_ok(fc.image(c), ids[c])
                    record["pattern_ok" if ok else "pattern_bad"] += 1
        if all(present):
            record["complete"] += 1
            record["max_spread_ns"] = max(record["max_spread_ns"], abs(int(ts[0]) - int(ts[1])))
        elif present[0]:
            record["missing_cam1"] += 1
            record["missing_cam1_image_none"] += fc.image(1) is None
            record["dropped_events"] += any(kind == irmocap.EventKind.CAMERA_DROPPED and camera == 1
                                            for kind, camera, _ in fc.events)
        if time.monotonic() > end:
            break


def events(session) -> list[dict]:
    return [{"kind": str(e.kind), "camera": e.camera, "name": e.camera_name, "t_ns": e.host_time_ns,
             "message": e.message} for e in session.source_events()]


def main() -> None:
    subprocess.run(["ip", "addr", "add", "127.0.0.2/8", "dev", "lo"], check=True)
    out: dict = {}
    scratch = tempfile.TemporaryDirectory(prefix="irmocap_aravis_")  # removed when the process ends
    work = Path(scratch.name)
    rig = work / "rig.toml"
    irmocap.thesis_rig(2, width=256, height=256).save(str(rig))

    out["cli_none"] = cli("cameras")  # nothing in this namespace yet
    cam1, cam2 = start_camera("127.0.0.1", "CAM1"), start_camera("127.0.0.2", "CAM2")
    try:
        out["discovered"] = wait_for({"CAM1", "CAM2"})
        out["cli_list"] = cli("cameras")
        out["cli_json"] = cli("cameras", "--json")

        # Going on without a lost camera.
        session = irmocap.Session(source=SPEC + "&on_loss=continue", rig=str(rig))
        grab(session, 2.0, out, "both")
        out["events_before"] = events(session)
        killed_ns = time.monotonic_ns()
        kill(cam2)
        grab(session, 1.5, out, "one")
        out["events_after_kill"] = events(session)
        out["killed_ns"] = killed_ns
        out["stats_continue"] = session.stats
        out["camera_stats"] = session.camera_stats
        session.stop()
        session.close()

        # Stopping with an error naming the camera.
        cam2 = start_camera("127.0.0.2", "CAM2")
        out["rediscovered"] = wait_for({"CAM1", "CAM2"})
        session = irmocap.Session(source=SPEC + "&on_loss=stop", rig=str(rig))
        frames = 0
        error = ""
        try:
            for _ in session:
                frames += 1
                if frames == 10:
                    kill(cam2)
                if frames > 200:
                    break
        except irmocap.CameraLostError as e:
            error = str(e)
        out["stop_policy"] = {"frames": frames, "error": error}
        session.close()
    finally:
        for camera in (cam1, cam2):
            if camera.poll() is None:
                kill(camera)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
