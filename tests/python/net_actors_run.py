"""Run inside a private network namespace (see test_streams_actors.py): `irmocap serve` on FOLDER
(rec/, a.toml, a.mocap, b.toml, b.mocap, props.toml) with two actors and the props, streaming
NatNet (unicast), VRPN, VMC and LSL at once, and a client we did not write on each: natnetsdk
(OptiTrack's Python sample) and the natnet PyPI client, motioncapture's VRPN client (net_vrpn_run.py client), python-osc
receivers on the two avatar ports (39539 for actor a, 39540 for b) and pylsl inlets. Also what the
same session computes for every frame (replayed here without pacing): the truth the clients' values
are compared with. argv: FOLDER LSL_CONFIG. Prints one line 'RESULT <json>'."""

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
FOLDER, CONFIG = Path(sys.argv[1]), sys.argv[2]
os.environ["LSLAPICFG"] = CONFIG  # before pylsl is imported: discovery stays on this machine

import irmocap  # noqa: E402

ROOT = irmocap.JOINT_NAMES.index("humanoidroot")  # the root bone (NatNet) and Hips (VMC)
ACTORS = [("a", FOLDER / "a.toml", FOLDER / "a.mocap"), ("b", FOLDER / "b.toml", FOLDER / "b.mocap")]
VMC_PORT = 39539
lock = threading.Lock()


def expected():
    """Per frame: each actor's joints (mm, None where unknown) and hips, each model's (found, position)."""
    frames = []
    with irmocap.Session(source=f"replay:{FOLDER / 'rec'}", actors=ACTORS, models=FOLDER / "props.toml") as s:
        for fc in s:
            joints = {name: [None if p is None else [float(v) for v in p]
                             for p in (skeleton[j] for j in irmocap.JOINT_NAMES)]
                      for name, skeleton in fc.skeletons.items()}
            frames.append({"frame": fc.index, "joints_mm": joints,
                           "hips_mm": {name: j[ROOT] for name, j in joints.items()},
                           "models": {name: [bool(m.found), m.position_mm.tolist()] for name, m in fc.models.items()}})
    return frames


def vmc_receivers():
    """A python-osc receiver per avatar port (one thread each, bundles in order); each bundle as
    {frame, actor, hips, trackers}."""
    from pythonosc.dispatcher import Dispatcher
    from pythonosc.osc_server import BlockingOSCUDPServer

    bundles = {0: [], 1: []}
    servers = []
    for k in (0, 1):
        current = {}

        def on_message(address, *args, k=k, current=current):  # python-osc handlers must return None
            with lock:
                if address == "/irmocap/frame":  # a new bundle starts (after /VMC/Ext/OK and /T)
                    current.clear()
                    current.update({"frame": int(args[0]), "actor": None, "hips": None, "trackers": {}})
                    bundles[k].append(current.copy())
                elif not bundles[k]:
                    return
                elif address == "/irmocap/actor":
                    bundles[k][-1]["actor"] = args[0]
                elif address == "/VMC/Ext/Bone/Pos" and args[0] == "Hips":
                    bundles[k][-1]["hips"] = list(args[1:4])
                elif address == "/VMC/Ext/Tra/Pos":
                    bundles[k][-1]["trackers"][args[0]] = list(args[1:4])

        dispatcher = Dispatcher()
        dispatcher.set_default_handler(on_message)
        server = BlockingOSCUDPServer(("127.0.0.1", VMC_PORT + k), dispatcher)
        threading.Thread(target=server.serve_forever, daemon=True).start()
        servers.append(server)
    return bundles, servers


def natnetsdk_client():
    """OptiTrack's sample client, unicast: its own parsers' results (frames and descriptions)."""
    from natnetsdk.NatNetClient import NatNetClient

    client = NatNetClient()
    client.set_client_address("127.0.0.1")
    client.set_server_address("127.0.0.1")
    client.set_use_multicast(False)
    client.set_print_level(0)
    unpack_frame = client._NatNetClient__unpack_mocap_data
    unpack_descriptions = client._NatNetClient__unpack_data_descriptions
    got = {"frames": [], "descriptions": []}

    def on_frame(data, packet_size, major, minor):
        offset, m = unpack_frame(data, packet_size, major, minor)
        skeletons = []
        for s in m.skeleton_data.skeleton_list:
            root = s.rigid_body_list[ROOT]
            skeletons.append([s.id_num, root.id_num, list(root.pos)])
        with lock:
            got["frames"].append({
                "frame": m.prefix_data.frame_number, "bytes_parsed": offset, "packet_size": packet_size,
                "rigid_bodies": [[b.id_num, list(b.pos), bool(b.tracking_valid)]
                                 for b in m.rigid_body_data.rigid_body_list],
                "skeletons": skeletons})
        return offset, m

    def on_descriptions(data, packet_size, major, minor):
        result = unpack_descriptions(data, packet_size, major, minor)
        d = result[1]
        with lock:
            got["descriptions"].append({
                "rigid_bodies": [[r.sz_name.decode(), r.id_num, r.parent_id] for r in d.rigid_body_list],
                "skeletons": [[s.name.decode(), s.id_num, len(s.rigid_body_description_list)]
                              for s in d.skeleton_list]})
        return result

    client._NatNetClient__unpack_mocap_data = on_frame
    client._NatNetClient__unpack_data_descriptions = on_descriptions
    return client, got


def natnet_pypi_client():
    """The natnet PyPI client, unicast: per frame its skeletons' ids and root bones, its rigid bodies."""
    import natnet

    client = natnet.NatNetClient(server_ip_address="127.0.0.1", local_ip_address="127.0.0.1", use_multicast=False)
    got = {"frames": [], "descriptions": []}

    def on_frame(f):
        with lock:
            got["frames"].append({
                "frame": f.prefix.frame_number,
                "rigid_bodies": [[b.id_num, list(b.pos), bool(b.tracking_valid)] for b in f.rigid_bodies],
                "skeletons": [[s.id_num, s.rigid_bodies[ROOT].id_num, list(s.rigid_bodies[ROOT].pos)]
                              for s in f.skeletons]})

    def on_descriptions(d):
        with lock:
            got["descriptions"].append({
                "rigid_bodies": [[r.name, r.id_num, r.parent_id] for r in d.rigid_bodies],
                "skeletons": [[s.name, s.id_num, len(s.rigid_body_descriptions)] for s in d.skeletons]})

    client.on_data_frame_received_event.handlers.append(on_frame)
    client.on_data_description_received_event.handlers.append(on_descriptions)
    return client, got


def main():
    truth = expected()
    bundles, vmc_servers = vmc_receivers()
    serve = subprocess.Popen(
        [sys.executable, "-c", "from irmocap.cli import main; main()", "serve", str(FOLDER / "rec"),
         *[f"--actor={name}={models},{mocap}" for name, models, mocap in ACTORS], "--models", str(FOLDER / "props.toml"),
         "--vrpn", "3883", "--natnet-unicast", "--vmc", f"127.0.0.1:{VMC_PORT}", "--lsl", "--loop", "--seconds", "7"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    for line in serve.stdout:
        if line.startswith(b"streaming "):
            break
    else:
        raise SystemExit(f"serve ended before streaming: {serve.stderr.read().decode()[-2000:]}")
    threading.Thread(target=serve.stdout.read, daemon=True).start()
    threading.Thread(target=serve.stderr.read, daemon=True).start()

    vrpn = subprocess.Popen([sys.executable, str(HERE / "net_vrpn_run.py"), "client", "4.0"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    client, natnet = natnetsdk_client()
    assert client.run(), "natnetsdk could not open its sockets"
    deadline = time.time() + 5
    while not client.connected() and time.time() < deadline:
        time.sleep(0.02)
    client.send_request(client.command_socket, client.NAT_REQUEST_MODELDEF, "", ("127.0.0.1", 1510))
    pypi, natnet_pypi = natnet_pypi_client()
    pypi.connect(timeout=5.0)
    pypi.request_modeldef()
    pypi.run_async()

    import pylsl

    lsl = {"skeleton_streams": {}, "samples": {}, "models": {}}
    inlets = {}
    for name in ("a", "b"):
        found = pylsl.resolve_byprop("name", f"irmocap skeleton {name}", timeout=3.0)
        if not found:  # told by the test (no stream for this actor)
            continue
        inlet = pylsl.StreamInlet(found[0])
        full = inlet.info(timeout=5.0)
        lsl["skeleton_streams"][full.name()] = full.desc().child_value("actor")
        inlets[name] = inlet
    (models_info,) = pylsl.resolve_byprop("name", "irmocap models", timeout=5.0)
    models_inlet = pylsl.StreamInlet(models_info)
    channels, c = [], models_inlet.info(timeout=5.0).desc().child("channels").child("channel")
    while not c.empty():
        channels.append(c.child_value("label"))
        c = c.next_sibling()
    for inlet in [*inlets.values(), models_inlet]:
        inlet.open_stream(timeout=5.0)
    end = time.time() + 3.0
    samples = {name: [] for name in inlets}
    model_samples = []
    while time.time() < end:
        for name, inlet in inlets.items():
            chunk, _ = inlet.pull_chunk(timeout=0.0)
            samples[name] += [[None if v != v else v for v in s] for s in chunk]
        chunk, _ = models_inlet.pull_chunk(timeout=0.0)
        model_samples += [[None if v != v else v for v in s] for s in chunk]
        time.sleep(0.02)
    lsl["samples"] = samples
    lsl["models"] = {"channels": channels, "samples": model_samples}

    out, err = vrpn.communicate(timeout=20)
    vrpn_result = {"samples": [json.loads(line) for line in out.splitlines() if line.startswith("[")],
                   "returncode": vrpn.returncode, "stderr": err[-2000:]}
    client.stop_threads = True  # its shutdown() joins a thread blocked in recvfrom
    pypi.shutdown()
    serve.wait(timeout=30)
    for server in vmc_servers:
        server.shutdown()
    with lock:
        result = {"expected": truth, "natnet": natnet, "natnet_pypi": natnet_pypi, "vrpn": vrpn_result,
                  "vmc": {str(k): v for k, v in bundles.items()}, "lsl": lsl, "serve_returncode": serve.returncode}
        print("RESULT " + json.dumps(result), flush=True)
    os._exit(0)  # client threads may be blocked in recvfrom


try:
    main()
except BaseException:  # say what went wrong instead of hanging on the clients' threads
    import traceback

    print("RESULT " + json.dumps({"error": traceback.format_exc()}), flush=True)
    os._exit(1)
