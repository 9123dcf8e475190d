"""VMC (OSC over UDP) received by python-osc, a client we did not write, inside a private network
namespace: the values that arrive are the published poses in the documented convention (metres,
Unity axes, bones local to their parents), every frame carries its number and timestamp."""

from __future__ import annotations


import numpy as np
import pytest

import irmocap
from net_helpers import quaternion_matrix, run_in_network_namespace
from test_mocap_session import FRAMES, actor_session  # noqa: F401  (the rendered actor fixture)

UNITY_FROM_WORLD = np.array([[1.0, 0, 0], [0, 0, 1], [0, 1, 0]])
MIRROR_X = np.diag([-1.0, 1.0, 1.0])
BONES = {"humanoidroot": "Hips", "vl15": "Spine", "vt10": "Chest", "vc7": "UpperChest", "skullbase": "Head",
         "l_shoulder": "LeftUpperArm", "l_elbow": "LeftLowerArm", "l_wrist": "LeftHand", "l_hip": "LeftUpperLeg",
         "l_knee": "LeftLowerLeg", "l_ankle": "LeftFoot", "l_metatarsal": "LeftToes"}
BONE_PARENT = {"vl15": "humanoidroot", "vt10": "vl15", "vc7": "vt10", "skullbase": "vc7", "l_shoulder": "vc7",
               "l_elbow": "l_shoulder", "l_wrist": "l_elbow", "l_hip": "humanoidroot", "l_knee": "l_hip",
               "l_ankle": "l_knee", "l_metatarsal": "l_ankle"}


def in_namespace(*args, timeout=120):
    return run_in_network_namespace("net_vmc_run.py", *args, timeout=timeout)


def matrix(q):
    return quaternion_matrix(*q)


def same_rotation(received_xyzw, expected_matrix):
    x, y, z, w = received_xyzw
    np.testing.assert_allclose(matrix((w, x, y, z)), expected_matrix, atol=2e-6)


def test_published_poses_arrive_in_the_documented_convention():
    result = in_namespace("publish")
    received, sent = result["received"], result["sent"]
    assert result["stats"]["sent"] == 5 and result["stats"]["send_errors"] == 0
    frames = [m for m in received if m[0] == "/irmocap/frame"]
    assert [m[1] for m in frames] == [1, 2, 3, 4, 5]
    assert [m[2] for m in frames] == [1_000_000_000 + f * 10_000_000 for f in range(1, 6)]
    assert sum(1 for m in received if m[0] == "/VMC/Ext/OK") == 5
    # Messages of one frame follow its /irmocap/frame message (one bundle per frame).
    starts = [i for i, m in enumerate(received) if m[0] == "/VMC/Ext/OK"] + [len(received)]
    for f, frame in enumerate(sent):
        messages = received[starts[f]:starts[f + 1]]
        bones = {m[1]: m[2:] for m in messages if m[0] == "/VMC/Ext/Bone/Pos"}
        assert len(bones) == 19  # every joint but sacroiliac
        p = np.array(frame["joints_mm"])
        r = [matrix(q) for q in frame["joint_rotations"]]
        names = list(irmocap.JOINT_NAMES)
        hips = bones["Hips"]
        np.testing.assert_allclose(hips[:3], UNITY_FROM_WORLD @ p[names.index("humanoidroot")] / 1000, atol=1e-6)
        same_rotation(hips[3:], UNITY_FROM_WORLD @ r[names.index("humanoidroot")] @ MIRROR_X)
        for joint, parent in BONE_PARENT.items():
            j, k = names.index(joint), names.index(parent)
            local = r[k].T @ (p[j] - p[k])
            np.testing.assert_allclose(bones[BONES[joint]][:3], MIRROR_X @ local / 1000, atol=2e-6)
            same_rotation(bones[BONES[joint]][3:], MIRROR_X @ r[k].T @ r[j] @ MIRROR_X)
        trackers = [m for m in messages if m[0] == "/VMC/Ext/Tra/Pos"]
        assert [t[1] for t in trackers] == ["cap"]  # the vest was not tracked in these frames
        np.testing.assert_allclose(trackers[0][2:5], UNITY_FROM_WORLD @ np.array(frame["cap"][0]) / 1000, atol=1e-6)
        same_rotation(trackers[0][5:], UNITY_FROM_WORLD @ matrix(frame["cap"][1]) @ UNITY_FROM_WORLD)


def test_a_replayed_session_streams_every_frame(actor_session):  # noqa: F811
    folder, _, _ = actor_session
    result = in_namespace("session", folder)
    sent, received = result["sent"], result["received"]
    assert len(sent) == FRAMES
    frames = [m[1] for m in received if m[0] == "/irmocap/frame"]
    # UDP on loopback with a slow receiver may lose a frame, and on a loaded machine deliver two
    # datagrams out of order (seen once: 0, 1, 3, 2, ...); the stream keeps going, each frame once.
    assert len(frames) >= FRAMES - 2 and len(set(frames)) == len(frames) and max(frames) == FRAMES - 1
    out_of_order = sum(1 for a, b in zip(frames, frames[1:]) if b < a)
    assert out_of_order <= 2, frames
    hips = {}
    current = None
    for m in received:
        if m[0] == "/irmocap/frame":
            current = m[1]
        elif m[0] == "/VMC/Ext/Bone/Pos" and m[1] == "Hips":
            hips[current] = m[2:5]
    checked = 0
    for s in sent:
        if s["hips_mm"] is not None and s["frame"] in hips:
            np.testing.assert_allclose(hips[s["frame"]], UNITY_FROM_WORLD @ np.array(s["hips_mm"]) / 1000, atol=1e-6)
            checked += 1
    assert checked >= FRAMES - 4


def test_a_vanished_receiver_never_stalls_the_server():
    result = in_namespace("vanish")
    frames = [m[1] for m in result["received"] if m[0] == "/irmocap/frame"]
    assert frames == [1, 2, 3]
    assert result["stats"]["sent"] + result["stats"]["dropped"] == 20  # every frame went out (or was superseded)
    assert result["stats"]["worst_publish_s"] < 0.05  # generous: the point is that it never waits for the receiver


def test_bad_options_are_refused():
    description = irmocap.StreamDescription(["cap"])
    with pytest.raises(ValueError, match="IPv4"):
        irmocap.VmcServer(description, host="avatar.local")
    with pytest.raises(ValueError, match="port"):
        irmocap.VmcServer(description, port=0)
