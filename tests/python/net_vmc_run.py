"""Run inside a private network namespace (see test_vmc.py): a python-osc receiver (a VMC client
we did not write) on 127.0.0.1, irmocap's VmcServer sending to it, either frames published from
here (argv[1] == 'publish') or a replayed session through StreamModule (argv[1] == 'session',
argv[2] the folder with rec/, models.toml, actor.mocap). Prints JSON: what was sent, what arrived."""

import json
import sys
import threading
import time

import numpy as np
from pythonosc.dispatcher import Dispatcher
from pythonosc.osc_server import ThreadingOSCUDPServer

import irmocap

received = []
lock = threading.Lock()


def on_message(address, *args):  # python-osc handlers must return None
    with lock:
        received.append([address, *args])


dispatcher = Dispatcher()
dispatcher.set_default_handler(on_message)
receiver = ThreadingOSCUDPServer(("127.0.0.1", 0), dispatcher)
port = receiver.server_address[1]
threading.Thread(target=receiver.serve_forever, daemon=True).start()

sent = []
if sys.argv[1] == "publish":
    rng = np.random.default_rng(4)
    description = irmocap.StreamDescription(["cap", "vest"], [], "actor")
    with irmocap.VmcServer(description, port=port) as server:
        for frame in range(1, 6):
            q = rng.normal(size=(20, 4))
            q /= np.linalg.norm(q, axis=1, keepdims=True)
            joints = rng.uniform(-1000, 1000, size=(20, 3))
            cap = (True, rng.uniform(-1000, 1000, 3), tuple(q[0]))
            vest = (False, rng.uniform(-1000, 1000, 3), tuple(q[1]))
            server.publish(frame, 1_000_000_000 + frame * 10_000_000, rigid_bodies=[cap, vest], joints_mm=joints,
                           joint_rotations=q)
            sent.append({"frame": frame, "joints_mm": joints.tolist(), "joint_rotations": q.tolist(),
                         "cap": [list(cap[1]), list(cap[2])]})
            time.sleep(0.05)
        time.sleep(0.2)
        stats = server.stats
elif sys.argv[1] == "vanish":
    # The avatar application goes away after 3 frames; the server keeps sending and never blocks.
    description = irmocap.StreamDescription(["cap"], [], "")
    with irmocap.VmcServer(description, port=port) as server:
        worst = 0.0
        for frame in range(1, 21):
            if frame == 4:
                receiver.shutdown()
                receiver.server_close()
            t0 = time.perf_counter()
            server.publish(frame, frame * 1000, rigid_bodies=[(True, (1.0, 2.0, 3.0), (1.0, 0.0, 0.0, 0.0))])
            worst = max(worst, time.perf_counter() - t0)
            sent.append({"frame": frame})
            time.sleep(0.01)
        time.sleep(0.2)
        stats = dict(server.stats, worst_publish_s=worst)
    with lock:
        print(json.dumps({"sent": sent, "received": received, "stats": stats}))
    sys.exit(0)
else:
    folder = sys.argv[2]
    actor = irmocap.SyntheticActor()
    server = irmocap.VmcServer(irmocap.describe_stream(actor.models(), True), port=port)
    server.start()
    with irmocap.Session(source=f"replay:{folder}/rec", models=f"{folder}/models.toml", mocap=f"{folder}/actor.mocap") as s:
        s.add_module(irmocap.StreamModule([server]))
        for fc in s:
            hips = fc.skeleton["humanoidroot"]
            sent.append({"frame": fc.index, "hips_mm": None if hips is None else hips.tolist()})
    time.sleep(0.3)
    server.stop()
    stats = server.stats
receiver.shutdown()
with lock:
    print(json.dumps({"sent": sent, "received": received, "stats": stats}))
