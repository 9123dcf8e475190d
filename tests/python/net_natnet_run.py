"""Run inside a private network namespace (see test_natnet.py): irmocap's NatNetServer publishing
synthetic frames on 127.0.0.1 and a NatNet client we did not write receiving them, chosen by
argv[1]: 'natnetsdk' (OptiTrack's Python sample client, unicast), 'natnet-unicast',
'natnet-multicast' (the natnet PyPI client), 'motioncapture' (libmotioncapture type optitrack,
multicast; with the count of datagrams seen on eth0 where there is one) or 'faults' (a client
that vanishes mid-stream and one that sends garbage, then a good client). Prints one line
'RESULT <json>': what was sent, what arrived, the server's counters."""

import json
import os
import socket
import sys
import threading
import time

import numpy as np

import irmocap

MODE = sys.argv[1]
# The cap's markers, as describe_stream gives them from a model (offsets from the body's position).
CAP_MARKERS = [("front", (60.0, 0.0, 20.0)), ("left", (-30.0, 50.0, 0.0)), ("right", (-30.0, -50.0, -20.0))]
DESCRIPTION = irmocap.StreamDescription(["cap", "wand"], [], "actor", rigid_body_markers=[CAP_MARKERS])
rng = np.random.default_rng(11)
lock = threading.Lock()
received = []
descriptions = []


def unit_quaternions(n):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def make_frame(number):
    q = unit_quaternions(22)
    joints = rng.uniform(-1500, 1500, size=(20, 3))
    return {
        "frame": number,
        "timestamp_ns": 5_000_000_000 + number * 8_333_333,
        "cap": [True, rng.uniform(-2000, 2000, 3).tolist(), q[20].tolist()],
        "wand": [False, rng.uniform(-2000, 2000, 3).tolist(), q[21].tolist()],
        "markers_mm": rng.uniform(-2000, 2000, size=(4, 3)).tolist(),
        "joints_mm": joints.tolist(),
        "joint_rotations": q[:20].tolist(),
    }


def publish(server, frame):
    server.publish(frame["frame"], frame["timestamp_ns"], rigid_bodies=[tuple(frame["cap"]), tuple(frame["wand"])],
                   markers_mm=np.array(frame["markers_mm"]), joints_mm=np.array(frame["joints_mm"]),
                   joint_rotations=frame["joint_rotations"])


def stream(server, sent, count, period=0.01):
    for _ in range(count):
        frame = make_frame(len(sent) + 1)
        publish(server, frame)
        sent.append(frame)
        time.sleep(period)


def rb(body_id, pos, rot, tracked, error):
    return {"id": int(body_id), "pos": list(pos), "rot_xyzw": list(rot), "tracked": bool(tracked),
            "error": float(error)}


# --- natnetsdk (OptiTrack's sample): its own parser's results, taken where it returns them ------
def run_natnetsdk(server_kwargs):
    from natnetsdk.NatNetClient import NatNetClient

    client = NatNetClient()
    client.set_client_address("127.0.0.1")
    client.set_server_address("127.0.0.1")
    client.set_use_multicast(False)
    client.set_print_level(0)
    unpack_frame = client._NatNetClient__unpack_mocap_data
    unpack_descriptions = client._NatNetClient__unpack_data_descriptions

    def on_frame(data, packet_size, major, minor):
        offset, m = unpack_frame(data, packet_size, major, minor)
        s = m.suffix_data
        skeletons = m.skeleton_data.skeleton_list
        with lock:
            received.append({
                "frame": m.prefix_data.frame_number,
                "mid_exposure": s.stamp_camera_mid_exposure, "timestamp": s.timestamp,
                "bytes_parsed": offset, "packet_size": packet_size,
                "rigid_bodies": [rb(b.id_num, b.pos, b.rot, b.tracking_valid, b.error)
                                 for b in m.rigid_body_data.rigid_body_list],
                "bones": [rb(b.id_num, b.pos, b.rot, b.tracking_valid, b.error)
                          for b in (skeletons[0].rigid_body_list if skeletons else [])],
                "labeled_markers": [[lm.id_num, list(lm.pos), lm.param]
                                    for lm in m.labeled_marker_data.labeled_marker_list],
                "other_markers": [list(p) for p in m.legacy_other_markers.marker_pos_list],
                "marker_sets": [[ms.model_name.decode(), len(ms.marker_pos_list)]
                                for ms in m.marker_set_data.marker_data_list],
            })
        return offset, m

    def on_descriptions(data, packet_size, major, minor):
        result = unpack_descriptions(data, packet_size, major, minor)
        d = result[1]
        with lock:
            descriptions.append({
                "marker_sets": [ms.marker_set_name.decode() for ms in d.marker_set_list],
                "rigid_bodies": [[r.sz_name.decode(), r.id_num, r.parent_id] for r in d.rigid_body_list],
                "rigid_body_markers": [[[m.marker_name, m.active_label, list(m.pos)] for m in r.rb_marker_list]
                                       for r in d.rigid_body_list],
                "skeletons": [[s.name.decode(), s.id_num,
                               [[b.sz_name.decode(), b.id_num, b.parent_id, list(b.pos)]
                                for b in s.rigid_body_description_list]] for s in d.skeleton_list],
            })
        return result

    client._NatNetClient__unpack_mocap_data = on_frame
    client._NatNetClient__unpack_data_descriptions = on_descriptions
    sent = []
    with irmocap.NatNetServer(DESCRIPTION, **server_kwargs) as server:
        assert client.run(), "natnetsdk could not open its sockets"
        deadline = time.time() + 5
        while not client.connected() and time.time() < deadline:
            time.sleep(0.02)
        info = {"connected": client.connected(), "application": client.get_application_name(),
                "natnet_version": list(client.get_nat_net_version_server())}
        client.send_request(client.command_socket, client.NAT_REQUEST_MODELDEF, "", ("127.0.0.1", 1510))
        stream(server, sent, 30)
        time.sleep(0.3)
        # Its shutdown() joins a thread blocked in recvfrom on Linux: stop it, leave the rest to exit.
        client.stop_threads = True
        stats, natnet_stats = server.stats, server.natnet_stats
    return {"info": info, "sent": sent, "stats": stats, "natnet_stats": natnet_stats}


# --- natnet (PyPI) -----------------------------------------------------------------------------
def natnet_frame(f):
    return {
        "frame": f.prefix.frame_number, "mid_exposure": f.suffix.stamp_camera_mid_exposure,
        "timestamp": f.suffix.timestamp,
        "rigid_bodies": [rb(b.id_num, b.pos, b.rot, b.tracking_valid, b.marker_error) for b in f.rigid_bodies],
        "bones": [rb(b.id_num, b.pos, b.rot, b.tracking_valid, b.marker_error)
                  for b in (f.skeletons[0].rigid_bodies if f.skeletons else [])],
        "labeled_markers": [[m.id_num, list(m.pos), m.param] for m in f.labeled_markers],
        "other_markers": [list(p) for p in f.unlabeled_marker_pos],
        "marker_sets": [[m.model_name, len(m.marker_pos_list)] for m in f.marker_sets],
    }


def natnet_client(multicast):
    import natnet

    client = natnet.NatNetClient(server_ip_address="127.0.0.1", local_ip_address="127.0.0.1",
                                 use_multicast=multicast)

    def on_frame(f):
        with lock:
            received.append(natnet_frame(f))

    def on_descriptions(d):
        with lock:
            descriptions.append({
                "marker_sets": [m.name for m in d.marker_sets],
                "rigid_bodies": [[r.name, r.id_num, r.parent_id] for r in d.rigid_bodies],
                "rigid_body_markers": [[[m.name, m.active_label, list(m.pos)] for m in r.markers] for r in d.rigid_bodies],
                "skeletons": [[s.name, s.id_num, [[b.name, b.id_num, b.parent_id, list(b.pos)]
                                                  for b in s.rigid_body_descriptions]] for s in d.skeletons],
            })

    client.on_data_frame_received_event.handlers.append(on_frame)
    client.on_data_description_received_event.handlers.append(on_descriptions)
    return client


def run_natnet(server_kwargs, multicast):
    sent = []
    with irmocap.NatNetServer(DESCRIPTION, **server_kwargs) as server:
        client = natnet_client(multicast)
        client.connect(timeout=5.0)
        info = {"connected": client.connected, "application": client.server_info.application_name,
                "natnet_version": list(client.server_info.nat_net_protocol_version.components)}
        client.request_modeldef()
        client.run_async()
        stream(server, sent, 30)
        time.sleep(0.3)
        client.shutdown()
        stats, natnet_stats = server.stats, server.natnet_stats
    return {"info": info, "sent": sent, "stats": stats, "natnet_stats": natnet_stats}


# --- motioncapture (libmotioncapture, type optitrack: multicast) --------------------------------
class Eth0Watch:
    """Counts the UDP datagrams to `port` that go out (or come in) on eth0, where the namespace has
    one (net_helpers' "host" network): what is served on loopback must not reach the network."""

    def __init__(self, port):
        self.port, self.count, self.stop = port, 0, threading.Event()
        try:
            self.sock = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(0x0003))  # ETH_P_ALL
            self.sock.bind(("eth0", 0))
        except OSError:
            self.sock = None  # no eth0 here
            return
        self.sock.settimeout(0.05)
        self.thread = threading.Thread(target=self.watch, daemon=True)
        self.thread.start()

    def watch(self):
        while not self.stop.is_set():
            try:
                frame = self.sock.recv(65536)
            except socket.timeout:
                continue
            if len(frame) < 14 + 20 + 8 or frame[12:14] != b"\x08\x00" or frame[14 + 9] != 17:  # IPv4, UDP
                continue
            udp = 14 + (frame[14] & 0x0F) * 4
            if int.from_bytes(frame[udp + 2:udp + 4], "big") == self.port:
                self.count += 1

    def finish(self):
        if self.sock is None:
            return None
        self.stop.set()
        self.thread.join()
        return self.count


def run_motioncapture(server_kwargs):
    import motioncapture

    sent = []
    eth0 = Eth0Watch(1511)
    with irmocap.NatNetServer(DESCRIPTION, **server_kwargs) as server:
        # As a newcomer writes it: the server's address and nothing else (the client joins the group
        # on "any interface", which the kernel resolves to the interface of the route to the group).
        mc = motioncapture.connect("optitrack", {"hostname": "127.0.0.1"})
        stop = threading.Event()

        def receive():
            while not stop.is_set():
                mc.waitForNextFrame()
                bodies = {name: [[float(v) for v in b.position],
                                 [float(b.rotation.w), float(b.rotation.x), float(b.rotation.y), float(b.rotation.z)]]
                          for name, b in mc.rigidBodies.items()}
                with lock:
                    received.append(bodies)

        threading.Thread(target=receive, daemon=True).start()
        stream(server, sent, 30)
        time.sleep(0.3)
        stop.set()
        stats, natnet_stats = server.stats, server.natnet_stats
    return {"sent": sent, "stats": stats, "natnet_stats": natnet_stats, "eth0_datagrams": eth0.finish()}


# --- faults: a client vanishes mid-stream, another sends garbage, a third is still served -------
def run_faults(server_kwargs):
    sent = []
    with irmocap.NatNetServer(DESCRIPTION, client_timeout_s=0.5, **server_kwargs) as server:
        quitter = natnet_client(False)
        quitter.connect(timeout=5.0)
        quitter.run_async()
        stream(server, sent, 10)
        quitter.stop_async()
        quitter._NatNetClient__command_socket.close()  # gone without NAT_DISCONNECT
        with lock:
            received_by_quitter = len(received)
            received.clear()
        garbage_list = [b"\x01", b"\x00\x00\xff\xff", os.urandom(700), b"\x4d\x00\x00\x00",
                        b"\x02\x00\x06\x00Erase\x00"]
        # A sender that never connected (its address may be forged): nothing bigger than what it sent.
        stranger = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        stranger.settimeout(0.3)
        stranger_replies = []
        for garbage in garbage_list + [b"\x04\x00\x00\x00", b"\x06\x00\x00\x00", b"\x0a\x00\x00\x00"]:
            stranger.sendto(garbage, ("127.0.0.1", 1510))
            try:
                reply, _ = stranger.recvfrom(65536)
                stranger_replies.append([len(garbage), len(reply)])
            except socket.timeout:
                stranger_replies.append([len(garbage), None])
        after_stranger = server.natnet_stats
        # A connected client that sends garbage gets a refusal that says why.
        rogue = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        rogue.settimeout(1.0)
        rogue.sendto(b"\x00\x00\x05\x00Ping\x00", ("127.0.0.1", 1510))  # NAT_CONNECT
        rogue.recvfrom(65536)  # NAT_SERVERINFO
        refusals = []
        for garbage in garbage_list:
            rogue.sendto(garbage, ("127.0.0.1", 1510))
            try:
                reply, _ = rogue.recvfrom(65536)
                refusals.append([int.from_bytes(reply[:2], "little"), reply[4:].split(b"\0")[0].decode()])
            except socket.timeout:
                refusals.append(None)
        rogue.sendto(b"\x09\x00\x00\x00", ("127.0.0.1", 1510))  # NAT_DISCONNECT
        stream(server, sent, 80)  # 0.8 s: the quitter times out meanwhile
        after_garbage = server.natnet_stats
        good = natnet_client(False)
        good.connect(timeout=5.0)
        good.run_async()
        stream(server, sent, 20)
        time.sleep(0.2)
        good.shutdown()
        stats, natnet_stats = server.stats, server.natnet_stats
    return {"sent_count": len(sent), "received_by_quitter": received_by_quitter, "refusals": refusals,
            "stranger_replies": stranger_replies, "after_stranger": after_stranger,
            "after_garbage": after_garbage, "stats": stats, "natnet_stats": natnet_stats,
            "good_frames": [r["frame"] for r in received]}


UNICAST = dict(multicast_group=None)
MULTICAST = dict(multicast_group="239.255.42.99")
if MODE == "natnetsdk":
    result = run_natnetsdk(UNICAST)
elif MODE == "natnet-unicast":
    result = run_natnet(UNICAST, False)
elif MODE == "natnet-multicast":
    result = run_natnet(MULTICAST, True)
elif MODE == "motioncapture":
    result = run_motioncapture(MULTICAST)
elif MODE == "faults":
    result = run_faults(UNICAST)
else:
    raise SystemExit(f"unknown mode {MODE}")
with lock:
    result["received"] = received[:]
    result["descriptions"] = descriptions[:]
sys.stdout.flush()
print("RESULT " + json.dumps(result), flush=True)
os._exit(0)  # client threads may be blocked in recvfrom
