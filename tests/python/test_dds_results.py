"""Issue 18, item 3: a session's results on DDS with ROS 2 names and types (rt/irmocap/markers,
rt/irmocap/skeleton as geometry_msgs/msg/PoseArray, rt/tf as tf2_msgs/msg/TFMessage), read by a
subscriber written with the Python `cyclonedds` package -- a separate DDS implementation that
declares the ROS 2 types itself (ros2_subscriber.py) -- in metres as REP 103 asks."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import irmocap
from irmocap import simulate

from dds_helpers import dds_built, private_domain, use_loopback

pytestmark = pytest.mark.skipif(not dds_built(), reason="built without Cyclone DDS (IRMOCAP_WITH_DDS=OFF)")
FPS = 60.0
FRAMES = 30


def quaternion_matrix(q) -> np.ndarray:
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def test_a_cyclonedds_python_subscriber_reads_the_results_with_the_ros2_types(tmp_path, monkeypatch) -> None:
    pytest.importorskip("cyclonedds", reason="the Python cyclonedds package (requirements-dev.txt)")
    env = use_loopback(monkeypatch)
    domain = private_domain() + 2
    actor = irmocap.SyntheticActor()
    poses = [actor.pose("walking", f / FPS) for f in range(FRAMES)]
    irmocap.render_session(tmp_path / "rec", simulate.thesis_rig(2), np.stack([p["markers_mm"] for p in poses]), FPS,
                           marker_names=poses[0]["labels"])
    irmocap.save_models(tmp_path / "models.toml", actor.models())
    actor.config().save(tmp_path / "actor.mocap")
    subscriber = subprocess.Popen([sys.executable, str(Path(__file__).with_name("ros2_subscriber.py")), str(domain),
                                   "2.0"], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert subscriber.stdout.readline().strip() == "ready"
        expected = []
        with irmocap.Session(source=f"replay:{tmp_path / 'rec'}", models=tmp_path / "models.toml",
                             mocap=tmp_path / "actor.mocap") as s:
            s.add_module(irmocap.dds_results(domain, wait_for_subscriber_s=20.0))
            for fc in s:
                models = {name: match.world_from_model for name, match in fc.models.items() if match.found}
                joints = [fc.skeleton[name] for name in irmocap.JOINT_NAMES]
                expected.append((fc.timestamps_ns[0], fc.confirmed3d.copy(), models, joints))
        out, err = subscriber.communicate(timeout=60)
    finally:
        if subscriber.poll() is None:
            subscriber.kill()
    assert subscriber.returncode == 0, err
    received = json.loads(out.strip().splitlines()[-1])
    markers, skeletons, tf = received["rt/irmocap/markers"], received["rt/irmocap/skeleton"], received["rt/tf"]
    assert len(markers) == len(skeletons) == len(tf) == FRAMES, {k: len(v) for k, v in received.items()}
    for (stamp_ns, confirmed, models, joints), m, sk, t in zip(expected, markers, skeletons, tf):
        assert m["stamp"] == [stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000]
        assert m["frame_id"] == sk["frame_id"] == "world"
        # Metres (REP 103), the same doubles as the session's millimetres / 1000.
        assert np.array_equal(np.array(m["positions"]).reshape(-1, 3), confirmed * 1e-3)
        assert all(q == [0.0, 0.0, 0.0, 1.0] for q in m["orientations"])
        assert len(sk["positions"]) == len(irmocap.JOINT_NAMES)
        for joint, position in zip(joints, sk["positions"]):
            if joint is None:
                assert np.all(np.isnan(position))
            else:
                assert np.array_equal(position, joint * 1e-3)
        assert sorted(x["child"] for x in t["transforms"]) == sorted(models)
        for x in t["transforms"]:
            rotation, translation = models[x["child"]]
            assert x["frame_id"] == "world"
            assert np.array_equal(x["translation"], translation * 1e-3)
            assert np.linalg.norm(x["rotation"]) == pytest.approx(1.0, abs=1e-12)
            assert np.allclose(quaternion_matrix(x["rotation"]), rotation, atol=1e-9)
    assert sum(len(t["transforms"]) for t in tf) > 0 and sum(not np.all(np.isnan(sk["positions"])) for sk in skeletons)
