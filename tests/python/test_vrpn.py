"""VRPN received by the VRPN client inside PyPI motioncapture (a client we did not write), all in a
private network namespace: the tracker poses that arrive equal the published ones (metres, world
axes unchanged, quaternions), a client that disconnects mid-stream and a client that sends garbage
are counted and reported while the server keeps publishing and serving. (motioncapture does not
expose the message time or the 'irmocap frame' message; the C++ test checks those.)"""

from __future__ import annotations


import numpy as np
import pytest

import irmocap
from net_helpers import quaternion_matrix, run_in_network_namespace
from test_mocap_session import FRAMES, actor_session  # noqa: F401  (the rendered actor fixture)

pytest.importorskip("motioncapture")


def in_namespace(*args, timeout=60):
    return run_in_network_namespace("net_vrpn_run.py", *args, timeout=timeout)


def matrix(q):
    return quaternion_matrix(*q)


def normalized(q):
    q = np.asarray(q, dtype=float)
    return q / np.linalg.norm(q)


def check_samples(samples, sent):
    """Every sample equals a published pose: rigid bodies of one frame, skeleton = one joint of one frame
    (motioncapture keeps one pose per device: the last sensor it received)."""
    frames = {int(f): v for f, v in sent.items()}
    names = set()
    for name, position, wxyz in samples:
        names.add(name)
        p = np.array(position)
        if name in ("cap", "vest"):
            # The frame number is encoded in the published values (cap x = 100 + f mm, vest y = 50 + f mm).
            f = round(p[0] * 1000 - 100) if name == "cap" else round(p[1] * 1000 - 50)
            assert f in frames, (name, position)
            want_p, want_q = frames[f][name]
            candidates = [(np.array(want_p) / 1000.0, want_q)]
        else:
            assert name == "actor", name
            candidates = [(np.array(v["joints"][j]) / 1000.0, v["rotations"][j]) for v in frames.values() for j in range(20)]
        best = min(candidates, key=lambda c: np.linalg.norm(c[0] - p))
        np.testing.assert_allclose(p, best[0], atol=1e-5)  # metres; motioncapture keeps float32
        np.testing.assert_allclose(matrix(normalized(wxyz)), matrix(normalized(best[1])), atol=1e-5)
    return names


def test_motioncapture_receives_the_published_poses_and_faults_are_counted():
    result = in_namespace("publish")
    a, b = result["a"], result["b"]
    assert a["returncode"] == 0 and b["returncode"] == 0, a["stderr"] + b["stderr"]
    assert len(a["samples"]) > 20, a["stderr"]
    assert check_samples(a["samples"], result["sent"]) == {"cap", "vest", "actor"}
    # Client A's exit is a disconnect mid-stream: counted, and the server kept publishing and serving.
    stats, clients = result["stats"], result["client_stats"]
    assert result["disconnect_seen"] and clients["clients_disconnected"] >= 1
    assert result["published_after"] > result["published_at_disconnect"] + 20
    assert check_samples(b["samples"], result["sent"]) == {"cap", "vest", "actor"}, "client B got nothing"
    # The HTTP request was refused with a reported error; nothing else went wrong.
    assert result["garbage_closed"]
    assert clients["protocol_errors"] == 1 and clients["clients_dropped"] == 1
    assert "not a VRPN 07 cookie" in clients["last_error"]
    assert clients["clients_accepted"] == 3
    assert stats["send_errors"] == 0 and stats["published"] == len(result["sent"])


def test_a_replayed_session_reaches_motioncapture(actor_session):  # noqa: F811
    folder, actor, _ = actor_session
    result = in_namespace("session", folder)
    assert result["connected"]
    sent = result["sent"]
    assert len(sent) == FRAMES
    samples = result["client"]["samples"]
    names = {s[0] for s in samples}
    models = {m.name for m in actor.models()}
    assert models <= names, (names, result["client"]["stderr"])
    matched = 0
    for name, position, wxyz in samples:
        if name not in models:
            continue
        # The frame whose model pose this is (the client samples at its own rate).
        poses = [s["models"][name] for s in sent if s["models"][name][0]]
        best = min(poses, key=lambda m: np.linalg.norm(np.array(m[1]) / 1000 - np.array(position)))
        np.testing.assert_allclose(position, np.array(best[1]) / 1000, atol=1e-5)
        np.testing.assert_allclose(matrix(normalized(wxyz)), np.array(best[2]), atol=1e-5)
        matched += 1
    assert matched >= 10
    assert result["stats"]["published"] == FRAMES and result["client_stats"]["protocol_errors"] == 0


def test_bad_options_and_names_are_refused():
    with pytest.raises(ValueError, match="IPv4"):
        irmocap.VrpnServer(irmocap.StreamDescription(["cap"]), host="mocap.local").start()
    with pytest.raises(ValueError, match="'@'"):
        irmocap.VrpnServer(irmocap.StreamDescription(["cap@1"]))
    with pytest.raises(ValueError, match="two devices"):
        irmocap.VrpnServer(irmocap.StreamDescription(["actor"], [], "actor"))
    server = irmocap.VrpnServer(irmocap.StreamDescription(["cap", "vest"], [], "actor"), port=0)
    assert server.device_names == ["cap", "vest", "actor", "irmocap"]
    assert isinstance(server, irmocap.StreamServer)
