"""Lab Streaming Layer: a replayed session's skeleton, models and markers reach a pylsl inlet and
LabRecorder (recorded to XDF, read back with pyxdf), all inside a private network namespace with
loopback-only discovery. Received values equal pushed values."""

from __future__ import annotations

import numpy as np
import pyxdf

from net_helpers import run_in_network_namespace
from irmocap.lsl import MARKERS_STREAM, MODELS_STREAM, SKELETON_STREAM, loopback_config
from test_mocap_session import FRAMES, actor_session  # noqa: F401  (the rendered actor fixture)


def test_inlet_and_labrecorder_get_what_we_pushed(actor_session, tmp_path):  # noqa: F811
    folder, _, _ = actor_session
    config = loopback_config(tmp_path / "lsl_api.cfg")
    xdf = tmp_path / "take.xdf"
    result = run_in_network_namespace("net_lsl_run.py", folder, config, xdf, timeout=180)
    pushed = result["pushed"]
    assert len(pushed) >= FRAMES - 2  # the callback thread may skip a frame under load, never the pipeline
    sent_skeleton = np.array([p["skeleton"] for p in pushed], dtype=float)
    received = np.array(result["received"], dtype=float)
    assert received.shape == sent_skeleton.shape
    np.testing.assert_array_equal(received, sent_skeleton)  # double64 channels: exact, NaN where unknown
    assert np.all(np.diff(received[:, 0]) > 0)  # frame numbers increase
    assert np.isfinite(received[:, 2:]).mean() > 0.9

    streams, _ = pyxdf.load_xdf(str(xdf))
    by_name = {s["info"]["name"][0]: s for s in streams}
    assert {SKELETON_STREAM, MODELS_STREAM, MARKERS_STREAM} <= set(by_name)
    for name, key in ((SKELETON_STREAM, "skeleton"), (MODELS_STREAM, "models"), (MARKERS_STREAM, "markers")):
        recorded = np.asarray(by_name[name]["time_series"], dtype=float)
        np.testing.assert_array_equal(recorded, np.array([p[key] for p in pushed], dtype=float))
    labels = [c["label"][0] for c in by_name[SKELETON_STREAM]["info"]["desc"][0]["channels"][0]["channel"]]
    assert labels[:4] == ["frame", "mid_exposure", "skullbase_x", "skullbase_y"]
