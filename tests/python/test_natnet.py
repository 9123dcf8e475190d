"""NatNet received by clients we did not write, each inside a private network namespace with the
server: OptiTrack's own Python sample client (natnetsdk), the natnet PyPI client (unicast and
multicast) and libmotioncapture (motioncapture, type optitrack, multicast). The values that arrive
are the published ones in the documented convention (natnet_packets.h: metres, Y up, bones local
to their parents); every frame carries its number and mid-exposure timestamp. Faults: a client
that vanishes mid-stream and one that sends garbage are counted, and the server keeps serving."""

from __future__ import annotations


import numpy as np
import pytest

import irmocap
from net_helpers import quaternion_matrix, run_in_network_namespace

Y_UP_FROM_Z_UP = np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]])  # (x, y, z) -> (x, z, -y)


def in_namespace(mode, network="multicast-lo", timeout=60):
    # Served on loopback; "host" is a usual machine's network (net_helpers.NETWORK_SETUP).
    return run_in_network_namespace("net_natnet_run.py", mode, timeout=timeout, network=network,
                                    result_prefix="RESULT ")


def matrix(w, x, y, z):
    return quaternion_matrix(w, x, y, z)


def from_xyzw(q):
    x, y, z, w = q
    return matrix(w, x, y, z)


def check_frame(got, sent):
    """One received frame against the published one."""
    assert got["frame"] == sent["frame"]
    assert got["mid_exposure"] == sent["timestamp_ns"]
    assert got["timestamp"] == pytest.approx(sent["timestamp_ns"] * 1e-9, abs=1e-12)
    bodies = got["rigid_bodies"]
    assert [b["id"] for b in bodies] == [1, 2]
    assert [b["tracked"] for b in bodies] == [True, False]
    for body, (tracked, position, q) in zip(bodies, [sent["cap"], sent["wand"]]):
        np.testing.assert_allclose(body["pos"], Y_UP_FROM_Z_UP @ np.array(position) / 1000, atol=1e-6)
        np.testing.assert_allclose(from_xyzw(body["rot_xyzw"]), Y_UP_FROM_Z_UP @ matrix(*q) @ Y_UP_FROM_Z_UP.T,
                                   atol=1e-6)
    # Skeleton: id 3 (after the two rigid bodies), bone ids (3 << 16) | (joint + 1).
    names = list(irmocap.JOINT_NAMES)
    parent = {j: None if p is None else names.index(p) for j, p in enumerate(parents())}
    bones = got["bones"]
    assert [b["id"] for b in bones] == [(3 << 16) | (j + 1) for j in range(20)]
    assert all(b["tracked"] for b in bones)
    p = np.array(sent["joints_mm"])
    r = [matrix(*q) for q in sent["joint_rotations"]]
    for j, bone in enumerate(bones):
        if parent[j] is None:
            np.testing.assert_allclose(bone["pos"], Y_UP_FROM_Z_UP @ p[j] / 1000, atol=1e-6)
            np.testing.assert_allclose(from_xyzw(bone["rot_xyzw"]), Y_UP_FROM_Z_UP @ r[j], atol=1e-6)
        else:
            k = parent[j]
            np.testing.assert_allclose(bone["pos"], r[k].T @ (p[j] - p[k]) / 1000, atol=2e-6)
            np.testing.assert_allclose(from_xyzw(bone["rot_xyzw"]), r[k].T @ r[j], atol=2e-6)
    # Every 3D marker: unlabelled (model 0, ids after the labels, flags 0x02 | 0x10), and in the
    # legacy "other markers" list.
    markers = np.array(sent["markers_mm"]) @ Y_UP_FROM_Z_UP.T / 1000
    assert [m[0] for m in got["labeled_markers"]] == [1, 2, 3, 4]
    assert [m[2] for m in got["labeled_markers"]] == [0x12] * 4
    np.testing.assert_allclose([m[1] for m in got["labeled_markers"]], markers, atol=1e-6)
    np.testing.assert_allclose(got["other_markers"], markers, atol=1e-6)
    assert got["marker_sets"] == [["cap", 0], ["wand", 0], ["actor", 0], ["all", 0]]


def parents():
    """The H-Anim parent name of each joint in JOINT_NAMES order (None for humanoidroot)."""
    jp = irmocap.JOINT_PARENTS
    if isinstance(jp, dict):
        return [jp.get(n) for n in irmocap.JOINT_NAMES]
    return [None if p is None or p == "" or p == -1 else (p if isinstance(p, str) else irmocap.JOINT_NAMES[p])
            for p in jp]


def check_descriptions(descriptions):
    assert descriptions, "no model definitions arrived"
    d = descriptions[-1]
    assert d["marker_sets"] == ["cap", "wand", "actor", "all"]
    # Parent -1 (none); the natnet client reads ids as uint32, OptiTrack's sample as int32.
    assert [[n, i, p & 0xFFFFFFFF] for n, i, p in d["rigid_bodies"]] == [["cap", 1, 0xFFFFFFFF], ["wand", 2, 0xFFFFFFFF]]
    # The cap lists its markers: names, passive (active label 0), offsets in metres in NatNet's Y-up axes.
    cap, wand = d["rigid_body_markers"]
    assert wand == [] and [m[0] for m in cap] == ["front", "left", "right"] and [m[1] for m in cap] == [0, 0, 0]
    np.testing.assert_allclose([m[2] for m in cap], [[0.06, 0.02, 0.0], [-0.03, 0.0, -0.05], [-0.03, -0.02, 0.05]],
                               atol=1e-7)
    (name, skeleton_id, bones), = d["skeletons"]
    assert (name, skeleton_id) == ("actor", 3)
    names = list(irmocap.JOINT_NAMES)
    assert [b[0] for b in bones] == names
    assert [b[1] for b in bones] == list(range(1, 21))
    assert [b[2] for b in bones] == [0 if p is None else names.index(p) + 1 for p in parents()]


def check_stream(result, min_frames=20):
    sent = {f["frame"]: f for f in result["sent"]}
    got = result["received"]
    assert len(got) >= min_frames, f"only {len(got)} of {len(sent)} frames arrived"
    assert len({g["frame"] for g in got}) == len(got), "a frame arrived twice"
    for g in got:
        check_frame(g, sent[g["frame"]])
    assert result["natnet_stats"]["bad_requests"] == 0
    assert result["stats"]["sent"] == len(sent)


def test_optitrack_sample_client_natnetsdk_unicast():
    result = in_namespace("natnetsdk")
    assert result["info"]["connected"] and result["info"]["application"] == "irmocap"
    assert result["info"]["natnet_version"][:2] == [4, 1]
    for g in result["received"]:
        assert g["bytes_parsed"] == g["packet_size"] - 4, "the sample parsed the frame up to the end-of-data tag"
    check_stream(result)
    check_descriptions(result["descriptions"])


@pytest.mark.parametrize("mode,network", [("natnet-unicast", "multicast-lo"), ("natnet-multicast", "multicast-lo"),
                                          ("natnet-multicast", "host")])
def test_natnet_client(mode, network):
    result = in_namespace(mode, network)
    assert result["info"]["connected"] and result["info"]["application"] == "irmocap"
    assert result["info"]["natnet_version"][:2] == [4, 1]
    check_stream(result)
    check_descriptions(result["descriptions"])
    # The clients the server knows: the unicast one (it sends keep-alives); multicast receivers
    # are not known.
    assert result["stats"]["clients"] == (None if mode == "natnet-multicast" else 1)


# "host": the client on 127.0.0.1 on a usual machine, where it joins the group on the interface of
# the route to the group (eth0), which never sees loopback traffic: it connected and then waited
# forever for a frame until the server joined the group on loopback itself.
@pytest.mark.parametrize("network", ["host", "multicast-lo"])
def test_motioncapture_optitrack_on_loopback(network):
    result = in_namespace("motioncapture", network)
    if network == "host":
        assert result["eth0_datagrams"] == 0, "frames served on loopback went out on eth0"
    got = [frame for frame in result["received"] if frame]
    assert len(got) >= 20, f"only {len(got)} frames with rigid bodies arrived"
    by_position = {tuple(np.round(Y_UP_FROM_Z_UP @ np.array(f["cap"][1]) / 1000, 4)): f for f in result["sent"]}
    for bodies in got:
        assert "cap" in bodies
        position, q = bodies["cap"]
        sent = by_position[tuple(np.round(position, 4))]  # the frame it came from
        np.testing.assert_allclose(position, Y_UP_FROM_Z_UP @ np.array(sent["cap"][1]) / 1000, atol=1e-6)
        np.testing.assert_allclose(matrix(*q), Y_UP_FROM_Z_UP @ matrix(*sent["cap"][2]) @ Y_UP_FROM_Z_UP.T, atol=1e-6)


def test_a_vanished_client_and_garbage_are_counted_and_streaming_goes_on():
    result = in_namespace("faults")
    assert result["received_by_quitter"] >= 5
    # A sender that never connected got no answer bigger than its request (a forged source address
    # must not turn the server into an amplifier): a 1-byte datagram once got 142 bytes.
    for sent, received in result["stranger_replies"]:
        assert received is None or received <= sent, result["stranger_replies"]
    assert result["stranger_replies"][0] == [1, None]
    assert result["after_stranger"]["unanswered"] >= 6 and result["after_stranger"]["clients"] == 0
    # Each garbage datagram of a connected client got a refusal that says why.
    assert all(r is not None and r[0] == 100 for r in result["refusals"]), result["refusals"]
    assert "malformed" in result["refusals"][0][1]
    assert "message id 77" in result["refusals"][3][1]
    assert "unknown command 'Erase'" in result["refusals"][4][1]
    after = result["after_garbage"]
    assert after["bad_requests"] == 10  # the stranger's five and the client's
    assert after["clients_timed_out"] == 1 and after["clients"] == 0
    # (the quitter timed out while the stranger waited for answers; the client's garbage came after)
    assert "unknown command 'Erase'" in after["last_error"]
    assert "has not connected" in result["after_stranger"]["last_error"]
    # The pipeline side never waited, and a client connecting afterwards gets the newest frames.
    assert result["stats"]["published"] == result["sent_count"] == 110
    assert result["stats"]["sent"] + result["stats"]["dropped"] == 110
    assert len(result["good_frames"]) >= 15
    assert max(result["good_frames"]) == 110


def test_bad_options_are_refused():
    description = irmocap.StreamDescription(["cap"], [], "")
    with pytest.raises(ValueError, match="multicast"):
        irmocap.NatNetServer(description, multicast_group="10.1.2.3")
    with pytest.raises(ValueError, match="up_axis"):
        irmocap.NatNetServer(description, up_axis="x")
    server = irmocap.NatNetServer(description, local_ip="127.0.0.1", command_port=0, data_port=0, multicast_group=None)
    with server:
        assert server.command_port > 0 and server.data_port > 0 and server.command_port != server.data_port
        assert server.natnet_stats["clients"] == 0


def test_describe_stream_gives_each_model_marker_relative_to_the_body_position():
    markers = np.array([[0.0, 0.0, 0.0], [100.0, 0.0, 0.0], [0.0, 80.0, 0.0], [0.0, 0.0, 60.0]])
    centroid = irmocap.RigidModel("cap", markers, marker_names=["a", "b", "c", "d"])
    at_marker = irmocap.RigidModel("wand", markers, position_marker=1)
    d = irmocap.describe_stream([centroid, at_marker])
    cap, wand = d.rigid_body_markers
    assert [name for name, _ in cap] == ["a", "b", "c", "d"] and [name for name, _ in wand] == ["M1", "M2", "M3", "M4"]
    np.testing.assert_allclose([o for _, o in cap], markers - markers.mean(axis=0))
    np.testing.assert_allclose([o for _, o in wand], markers - markers[1])
    with pytest.raises(ValueError, match="only 1"):
        irmocap.StreamDescription(["cap"], [], "", rigid_body_markers=[[], []])
