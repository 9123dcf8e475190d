"""Run inside a private network namespace (see test_vrpn.py). Modes:

  client SECONDS       the VRPN client inside PyPI motioncapture (a client we did not write) on
                       127.0.0.1:3883; prints JSON lines [name, position, [w, x, y, z]] per sample.
  publish              irmocap's VrpnServer on 127.0.0.1:3883 publishing synthetic frames at 200 Hz
                       while client A runs and exits (a disconnect mid-stream), a garbage client
                       talks HTTP to the port, then client B connects; prints JSON.
  session FOLDER       a replayed session (FOLDER/rec, models.toml, actor.mocap) streamed through
                       StreamModule to a motioncapture client; prints JSON.

motioncapture's connect blocks forever without a server: clients run as subprocesses with timeouts.
"""

import json
import math
import socket
import subprocess
import sys
import threading
import time

PORT = 3883


def run_client(seconds):
    import motioncapture

    mc = motioncapture.connect("vrpn", {"hostname": "127.0.0.1"})
    end = time.time() + seconds
    while time.time() < end:
        mc.waitForNextFrame()
        for name, body in mc.rigidBodies.items():
            q = body.rotation
            print(json.dumps([name, [float(v) for v in body.position], [q.w, q.x, q.y, q.z]]), flush=True)


def start_client(seconds):
    return subprocess.Popen([sys.executable, __file__, "client", str(seconds)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def finish_client(process, seconds):
    out, err = process.communicate(timeout=seconds + 10)
    samples = [json.loads(line) for line in out.splitlines() if line.startswith("[")]
    return {"samples": samples, "returncode": process.returncode, "stderr": err[-2000:]}


def wait_until(condition, timeout=5.0):
    end = time.time() + timeout
    while time.time() < end:
        if condition():
            return True
        time.sleep(0.01)
    return condition()


def quat_z(angle):  # (w, x, y, z), a rotation about world Z
    return (math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2))


def synthetic_frame(f):
    cap = (True, [100.0 + f, -200.0 + 0.5 * f, 1500.0], quat_z(0.01 * f))
    vest = (True, [-300.0, 50.0 + f, 1200.0 - 0.25 * f], quat_z(-0.02 * f))
    joints = [[j * 100.0 + 0.5 * f, 2000.0 - f, 900.0 + j] for j in range(20)]
    rotations = [quat_z(0.001 * f + 0.1 * j) for j in range(20)]
    return cap, vest, joints, rotations


def publish_mode():
    import irmocap

    server = irmocap.VrpnServer(irmocap.StreamDescription(["cap", "vest"], [], "actor"), port=PORT)
    server.start()
    sent = {}
    stop = threading.Event()

    def publisher():
        f = 0
        while not stop.is_set():
            f += 1
            cap, vest, joints, rotations = synthetic_frame(f)
            server.publish(f, 5_000_000_000 + f * 5_000_000, rigid_bodies=[cap, vest], joints_mm=joints,
                           joint_rotations=rotations)
            sent[f] = {"cap": [cap[1], cap[2]], "vest": [vest[1], vest[2]], "joints": joints, "rotations": rotations}
            time.sleep(0.005)

    thread = threading.Thread(target=publisher)
    thread.start()
    a = start_client(1.5)
    wait_until(lambda: server.client_stats["clients_connected"] >= 1)
    # A client that talks HTTP to the VRPN port is refused; the others are not disturbed.
    garbage = socket.create_connection(("127.0.0.1", PORT), timeout=3)
    garbage.sendall(b"GET / HTTP/1.0\r\n\r\n")
    garbage_closed = False
    try:
        while True:
            data = garbage.recv(4096)  # the server's cookie, then end of stream
            if not data:
                garbage_closed = True
                break
    except (socket.timeout, ConnectionResetError) as e:
        garbage_closed = isinstance(e, ConnectionResetError)
    garbage.close()
    client_a = finish_client(a, 1.5)  # client A exits: it disconnects mid-stream
    disconnect_seen = wait_until(lambda: server.client_stats["clients_disconnected"] >= 1)
    published_at_disconnect = server.stats["published"]
    time.sleep(0.3)
    published_after = server.stats["published"]
    b = start_client(1.0)
    client_b = finish_client(b, 1.0)
    stop.set()
    thread.join()
    result = {"sent": sent, "a": client_a, "b": client_b, "garbage_closed": garbage_closed,
              "disconnect_seen": disconnect_seen, "published_at_disconnect": published_at_disconnect,
              "published_after": published_after, "client_stats": server.client_stats}
    server.stop()
    result["stats"] = server.stats
    print(json.dumps(result))


def session_mode(folder):
    import irmocap

    actor = irmocap.SyntheticActor()
    server = irmocap.VrpnServer(irmocap.describe_stream(actor.models(), True), port=PORT)
    server.start()
    client = start_client(3.0)
    connected = wait_until(lambda: server.client_stats["clients_connected"] >= 1)
    time.sleep(0.5)  # the client creates its trackers once it has the device names
    sent = []
    with irmocap.Session(source=f"replay:{folder}/rec", models=f"{folder}/models.toml",
                         mocap=f"{folder}/actor.mocap") as s:
        s.add_module(irmocap.StreamModule([server]))
        for fc in s:
            sent.append({"frame": fc.index,
                         "models": {name: [bool(m.found), m.position_mm.tolist(), m.rotation.tolist()]
                                    for name, m in fc.models.items()}})
            time.sleep(0.02)  # about the client's 100 Hz, so that it samples many frames
    received = finish_client(client, 3.0)
    result = {"connected": connected, "sent": sent, "client": received, "client_stats": server.client_stats}
    server.stop()
    result["stats"] = server.stats
    print(json.dumps(result))


if __name__ == "__main__":
    if sys.argv[1] == "client":
        run_client(float(sys.argv[2]))
    elif sys.argv[1] == "publish":
        publish_mode()
    else:
        session_mode(sys.argv[2])
