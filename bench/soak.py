"""A long looped replay with everything on (issue 16): the actor's models and skeleton, a RAW
capture written every pass, a VRPN and a NatNet server each with a client reading. Resident
memory is sampled every 10 s; after a warm-up it must grow less than 1 %, and no frame may be
dropped anywhere (source, callback queue, servers' queues, RAW capture).

    .venv/bin/python bench/soak.py --minutes 30        # prints a markdown block for RELIABILITY.md
"""

from __future__ import annotations

import argparse
import socket
import struct
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

import irmocap
from irmocap import simulate

FPS = 120.0
FRAMES = 600  # 5 s a pass


def rss_bytes() -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) * 1024
    return 0


class NatNetClient(threading.Thread):
    """Connects (NAT_CONNECT), keeps alive every second, counts the frames it receives."""

    def __init__(self, command_port: int) -> None:
        super().__init__(daemon=True)
        self.socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.socket.bind(("127.0.0.1", 0))
        self.socket.settimeout(0.2)
        self.port = command_port
        self.frames = 0
        self.stop = threading.Event()

    def run(self) -> None:
        self.socket.sendto(b"\x00\x00\x05\x00Ping\x00", ("127.0.0.1", self.port))
        last_alive = time.monotonic()
        while not self.stop.is_set():
            if time.monotonic() - last_alive > 1.0:
                self.socket.sendto(b"\x0a\x00\x00\x00", ("127.0.0.1", self.port))
                last_alive = time.monotonic()
            try:
                data, _ = self.socket.recvfrom(65536)
            except socket.timeout:
                continue
            self.frames += struct.unpack_from("<H", data)[0] == 7  # NAT_FRAMEOFDATA


class VrpnClient(threading.Thread):
    """Connects over TCP, answers the cookie, reads (and counts) everything the server sends."""

    def __init__(self, port: int) -> None:
        super().__init__(daemon=True)
        self.socket = socket.create_connection(("127.0.0.1", port))
        self.socket.settimeout(0.2)
        self.bytes = 0
        self.stop = threading.Event()

    def run(self) -> None:
        cookie = b""
        while len(cookie) < 24 and not self.stop.is_set():
            try:
                cookie += self.socket.recv(24 - len(cookie))
            except socket.timeout:
                continue
        self.socket.sendall(cookie)
        while not self.stop.is_set():
            try:
                chunk = self.socket.recv(1 << 16)
            except socket.timeout:
                continue
            if not chunk:
                return
            self.bytes += len(chunk)


def render(folder: Path) -> None:
    actor = irmocap.SyntheticActor()
    poses = [actor.pose("walking", f / FPS) for f in range(FRAMES)]
    irmocap.render_session(folder / "rec", simulate.thesis_rig(2), np.stack([p["markers_mm"] for p in poses]), FPS,
                           marker_names=poses[0]["labels"])
    irmocap.save_models(folder / "models.toml", actor.models())
    actor.config().save(folder / "actor.mocap")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--minutes", type=float, default=30.0)
    parser.add_argument("--warmup-minutes", type=float, default=2.0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp_name:
        folder = Path(tmp_name)
        render(folder)
        models = irmocap.load_models(folder / "models.toml")
        description = irmocap.describe_stream(models, True)
        vrpn = irmocap.VrpnServer(description, host="127.0.0.1", port=0)
        natnet = irmocap.NatNetServer(description, local_ip="127.0.0.1", command_port=0, data_port=0,
                                      multicast_group=None)
        servers = [vrpn, natnet]
        for server in servers:
            server.start()
        clients = [NatNetClient(natnet.command_port), VrpnClient(vrpn.port)]
        for client in clients:
            client.start()
        started = time.monotonic()
        samples: list[tuple[float, int]] = []
        passes = frames = 0
        dropped = {"source": 0, "callback": 0, "raw": 0}
        raw_errors: list[str] = []
        next_sample = started
        while time.monotonic() - started < args.minutes * 60:
            with irmocap.Session(source=f"replay:{folder / 'rec'}", models=str(folder / "models.toml"),
                                 mocap=str(folder / "actor.mocap"), paced=True) as session:
                session.add_module(irmocap.StreamModule(servers))
                capture = irmocap.RawCapture()
                session.add_module(capture)
                capture.start(folder / "pass.raw", FRAMES // 2, overwrite=True)
                for fc in session:
                    frames += 1
                    if time.monotonic() >= next_sample:
                        samples.append((time.monotonic() - started, rss_bytes()))
                        next_sample += 10.0
                stats = session.stats
                dropped["source"] += stats["source_dropped"]
                dropped["callback"] += stats["callback_dropped"]
                capture.wait(30.0)
                status = capture.status
                dropped["raw"] += status["requested"] - status["captured"]
                if status["error"] or status["state"] != "written":
                    raw_errors.append(f"{status['state']}: {status['error']}")
            passes += 1
        for client in clients:
            client.stop.set()
        for server in servers:
            server.stop()
        server_dropped = sum(s.stats.get("dropped", 0) for s in servers)
    warm = [rss for t, rss in samples if t >= args.warmup_minutes * 60]
    base, end, peak = warm[0], warm[-1], max(warm)
    growth = (end - base) / base * 100
    print(f"soak: {args.minutes:g} min, {passes} passes, {frames} frames, {len(samples)} memory samples")
    print(f"| resident memory after {args.warmup_minutes:g} min | at the end | peak | growth |")
    print("|---:|---:|---:|---:|")
    print(f"| {base / 2**20:.1f} MB | {end / 2**20:.1f} MB | {peak / 2**20:.1f} MB | {growth:+.2f} % |")
    print(f"dropped: source {dropped['source']}, callback {dropped['callback']}, RAW capture {dropped['raw']}, "
          f"servers {server_dropped}; RAW errors: {raw_errors or 'none'}")
    print(f"clients: NatNet {clients[0].frames} frames, VRPN {clients[1].bytes} bytes")
    ok = growth < 1.0 and not any(dropped.values()) and server_dropped == 0 and not raw_errors
    print("soak:", "PASS" if ok else "FAIL")
    raise SystemExit(0 if ok else 1)


if __name__ == "__main__":
    main()
