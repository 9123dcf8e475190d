"""Issue 18, items 1-2: camera nodes publish their blobs on Cyclone DDS and Session(source="dds:...")
solves from them. 4 node processes replaying one camera each give, frame by frame and bit for bit, the 3D
markers and skeleton of one process replaying the take; a killed node is a camera-lost event within
200 ms and is taken back when it returns. Those two run inside a private network namespace (`unshare -rn`)
whose loopback has multicast on, with Cyclone DDS' default configuration (multicast discovery); the rest keep
their traffic on loopback by unicast discovery (dds_helpers.LOOPBACK_CONFIG). Each on a domain id of its own."""

from __future__ import annotations

import re
import signal
import time
from pathlib import Path

import numpy as np
import pytest

import irmocap
from irmocap import simulate

from dds_helpers import (dds_built, in_private_network, multicast_trace, node_env, private_domain, start_node,
                         use_loopback, uses_multicast)

pytestmark = pytest.mark.skipif(not dds_built(), reason="built without Cyclone DDS (IRMOCAP_WITH_DDS=OFF)")

FPS = 100.0
CAMERAS = ["cam0", "cam1", "cam2", "cam3"]


@pytest.fixture(scope="module")
def take(tmp_path_factory) -> Path:
    """The synthetic actor walking in front of 4 thesis cameras (small images), rendered to a session."""
    actor = irmocap.SyntheticActor()
    frames = 40
    poses = [actor.pose("walking", f / FPS) for f in range(frames)]
    folder = tmp_path_factory.mktemp("dds_take")
    rig = simulate.thesis_rig(4, width=320, height=240, focal_px=310.0)
    irmocap.render_session(folder / "rec", rig, np.stack([p["markers_mm"] for p in poses]), FPS,
                           marker_names=poses[0]["labels"])
    irmocap.save_models(folder / "models.toml", actor.models())
    actor.config().save(folder / "actor.mocap")
    return folder


def frame_results(fc) -> tuple:
    skeleton = fc.skeleton
    joints = tuple(None if skeleton[name] is None else skeleton[name].tobytes() for name in irmocap.JOINT_NAMES)
    return fc.markers3d.copy(), joints


def solve(session) -> list:
    return [frame_results(fc) for fc in session]


def test_four_node_processes_give_the_markers_and_skeleton_of_one_process(request, monkeypatch, tmp_path) -> None:
    if not in_private_network(request, monkeypatch):
        return  # it ran in the namespace
    take = request.getfixturevalue("take")
    trace_config, trace = multicast_trace(tmp_path)
    monkeypatch.setenv("CYCLONEDDS_URI", trace_config)  # the solver's configuration, traced
    env = node_env()
    domain = private_domain()
    options = dict(models=take / "models.toml", mocap=take / "actor.mocap", predict=False)
    # The nodes detect without the solver's predictions (no way back to them): the reference neither.
    with irmocap.Session(source=f"replay:{take / 'rec'}", **options) as s:
        reference = solve(s)
    assert len(reference) == 40 and sum(len(m) > 0 for m, _ in reference) == 40
    # Sets wait for a slow node (a loaded machine) rather than go out without it: this test is about
    # the data; the next one about timing.
    spec = f"dds:domain={domain}?cameras={','.join(CAMERAS)}&fps={FPS:g}&start_ms=20000&wait_ms=5000&loss_ms=10000"
    solver = irmocap.Session(source=spec, rig=str(take / "rec" / "rig.toml"), **options)
    # Each node at the recorded rate from its own start (no shared clock, which a node slow to start on a
    # loaded machine would miss, skipping frames); the sets wait for the slowest.
    nodes = [start_node(env, f"replay:{take / 'rec'}", take / "rec" / "rig.toml", domain, [camera], "--wait-s", "20",
                        "--paced") for camera in CAMERAS]
    try:
        with solver as s:
            distributed = solve(s)
            stats = s.stats
            events = s.source_events()
    finally:
        outputs = [node.communicate(timeout=30)[0] for node in nodes]
    for node, output in zip(nodes, outputs):
        assert node.returncode == 0, output
    assert uses_multicast(trace), trace.read_text(errors="replace")[-3000:]
    # As text: pytest shortens a tuple's repr, and a failure here (37 of 40 sets once, in a CI run
    # beside other load) must show every counter and the nodes' own reports.
    assert len(distributed) == len(reference), f"{len(distributed)} of {len(reference)} sets\n{dict(stats)}\n{events}\n" + "\n".join(outputs)
    assert stats["source_late_frames"] == 0 and stats["source_incomplete_sets"] == 0 and stats["source_dropped"] == 0, stats
    for f, ((markers, joints), (want_markers, want_joints)) in enumerate(zip(distributed, reference)):
        assert markers.tobytes() == want_markers.tobytes(), f"frame {f}: 3D markers differ"
        assert joints == want_joints, f"frame {f}: skeleton differs"


def test_a_killed_node_is_lost_within_200_ms_and_taken_back_when_it_returns(request, monkeypatch, tmp_path) -> None:
    if not in_private_network(request, monkeypatch):
        return  # it ran in the namespace
    env = node_env()
    domain = private_domain() + 1
    # A longer take: 6 s at 100 frames/s, 3 cameras (one per node); the walk's first 1.5 s over and
    # over, so that every camera always sees the actor.
    actor = irmocap.SyntheticActor()
    poses = [actor.pose("walking", (f % 150) / FPS) for f in range(600)]
    rig = simulate.thesis_rig(3, width=160, height=120, focal_px=155.0)
    irmocap.render_session(tmp_path / "rec", rig, np.stack([p["markers_mm"] for p in poses]), FPS)
    rec, rig_file = tmp_path / "rec", tmp_path / "rec" / "rig.toml"
    spec = f"dds:domain={domain}?cameras=cam0,cam1,cam2&fps={FPS:g}&loss_ms=100&start_ms=20000"
    clock_start_ns = time.monotonic_ns() + 5_000_000_000
    node_args = ("--wait-s", "20", "--clock-start-ns", str(clock_start_ns))
    with irmocap.Session(source=spec, rig=str(rig_file), predict=False) as s:
        nodes = {c: start_node(env, f"replay:{rec}", rig_file, domain, [c], *node_args) for c in ("cam0", "cam1", "cam2")}
        try:
            events, seen_cam2, frames = [], [], 0
            killed_ns = returned_ns = None
            for fc in s:
                frames += 1
                events += s.source_events()
                seen_cam2.append((time.monotonic_ns(), len(fc.markers2d[2]) > 0))
                now = time.monotonic_ns()
                if killed_ns is None and now > clock_start_ns + 1_500_000_000:
                    nodes["cam2"].send_signal(signal.SIGKILL)
                    killed_ns = time.monotonic_ns()
                if returned_ns is None and killed_ns is not None and now > killed_ns + 1_000_000_000:
                    nodes["cam2"].wait(timeout=10)
                    nodes["cam2"] = start_node(env, f"replay:{rec}", rig_file, domain, ["cam2"], *node_args)
                    returned_ns = time.monotonic_ns()
            events += s.source_events()
            stats = s.stats
        finally:
            outputs = {}
            for camera, node in nodes.items():
                if node.poll() is None:
                    node.wait(timeout=30)
                outputs[camera] = node.stdout.read() if node.stdout else ""
    assert killed_ns is not None and returned_ns is not None, (frames, events)
    lost = [e for e in events if e.kind == irmocap.SourceEventKind.CAMERA_LOST and e.camera_name == "cam2"]
    back = [e for e in events if e.kind == irmocap.SourceEventKind.CAMERA_RECOVERED and e.camera_name == "cam2"]
    assert len(lost) == 1, events
    assert 0 < lost[0].host_time_ns - killed_ns < 200_000_000, (lost[0].host_time_ns - killed_ns) * 1e-6
    assert len(back) == 1 and back[0].host_time_ns > returned_ns, events
    # The session went on with the others meanwhile, and cam2's blobs are back in the sets after it returned.
    during = [has for t, has in seen_cam2 if lost[0].host_time_ns < t < back[0].host_time_ns]
    after = [has for t, has in seen_cam2 if t > back[0].host_time_ns + 100_000_000]
    assert len(during) > 30 and not any(during)
    missing = [i for i, has in enumerate(after) if not has]
    assert len(after) > 30 and not missing, (missing, len(after), [str(e) for e in events], stats)
    assert not [e for e in events if e.camera_name in ("cam0", "cam1")], events
    assert stats["source_cameras_lost"] == 1 and stats["source_cameras_recovered"] == 1


def test_irmocap_replay_solves_from_camera_nodes(take, monkeypatch) -> None:
    """`irmocap replay dds:...` (and serve, through the same opening) takes camera nodes as its session."""
    from click.testing import CliRunner
    from irmocap.cli import main

    env = use_loopback(monkeypatch)
    domain = private_domain() + 3
    rig = take / "rec" / "rig.toml"
    nodes = [start_node(env, f"replay:{take / 'rec'}", rig, domain, [camera], "--wait-s", "20", "--paced")
             for camera in ("cam0", "cam1")]
    try:
        spec = f"dds:domain={domain}?cameras=cam0,cam1&start_ms=20000&wait_ms=5000&loss_ms=10000"
        result = CliRunner().invoke(main, ["replay", spec, "--rig", str(rig), "--models", str(take / "models.toml")])
    finally:
        outputs = [node.communicate(timeout=30)[0] for node in nodes]
    assert result.exit_code == 0, (result.output, outputs)
    assert re.search(r"^ frames +│ +40 $", result.output, re.MULTILINE), result.output
    assert re.search(r"^ model vest found +│ +100.0 % $", result.output, re.MULTILINE), result.output
    missing_rig = CliRunner().invoke(main, ["replay", f"dds:domain={domain}?cameras=cam0"])
    assert missing_rig.exit_code == 2 and "needs --rig" in missing_rig.output


def test_nodes_record_their_cameras_and_the_recordings_replay_to_the_same_blobs(take, monkeypatch, tmp_path) -> None:
    """Camera nodes send no pixels: a take is recorded on the camera hosts (`irmocap node --record`), and each
    host's folder replays to the very blobs the solver got from it; `irmocap record --source dds:...` says so."""
    from click.testing import CliRunner
    from irmocap.cli import main

    env = use_loopback(monkeypatch)
    domain = private_domain() + 4
    rig = take / "rec" / "rig.toml"
    spec = f"dds:domain={domain}?cameras={','.join(CAMERAS)}&fps={FPS:g}&start_ms=20000&wait_ms=5000&loss_ms=10000"
    halves = {"a": ["cam0", "cam1"], "b": ["cam2", "cam3"]}
    with irmocap.Session(source=spec, rig=str(rig), predict=False) as s:
        nodes = [start_node(env, f"replay:{take / 'rec'}", rig, domain, cameras, "--wait-s", "20", "--paced",
                            "--record", str(tmp_path / name)) for name, cameras in halves.items()]
        try:
            live = [[m.copy() for m in fc.markers2d] for fc in s]
        finally:
            outputs = [node.communicate(timeout=30)[0] for node in nodes]
    for node, output in zip(nodes, outputs):
        assert node.returncode == 0, output
        assert re.search(r"frames recorded +│ +40 in ", output), output
    assert len(live) == 40
    for h, (name, cameras) in enumerate(halves.items()):
        with irmocap.Session(source=f"replay:{tmp_path / name}", predict=False) as replayed:
            assert [replayed.rig[c].name for c in range(len(replayed.rig))] == cameras
            again = [[m.copy() for m in fc.markers2d] for fc in replayed]
        assert len(again) == 40
        for f in range(40):
            for k in range(2):
                assert again[f][k].tobytes() == live[f][2 * h + k].tobytes(), f"frame {f}, {cameras[k]}: blobs differ"
    refused = CliRunner().invoke(main, ["record", "--source", spec, "--out", str(tmp_path / "solver")])
    assert refused.exit_code == 2 and "irmocap node" in refused.output and "--record" in refused.output, refused.output
    assert not (tmp_path / "solver").exists()


def test_a_node_replaying_its_take_from_memory_publishes_the_blobs_of_the_decoded_replay(take, monkeypatch) -> None:
    """`replay:FOLDER?preload_mb=N` holds the whole take in memory before the clock starts (a camera host has its
    image in memory when it arrives; it decodes no PNG): a node on it publishes, frame by frame and bit for bit, the
    blobs of the replay decoded frame by frame, and the one-process replay from memory solves the same markers. A take
    beyond N MB is refused before anything is published, with what to do."""
    from click.testing import CliRunner
    from irmocap.cli import main

    with irmocap.Session(source=f"replay:{take / 'rec'}", predict=False) as s:
        decoded = [([m.copy() for m in fc.markers2d], fc.markers3d.copy()) for fc in s]
    with irmocap.Session(source=f"replay:{take / 'rec'}?preload_mb=50", predict=False) as s:
        from_memory = [([m.copy() for m in fc.markers2d], fc.markers3d.copy()) for fc in s]
    assert len(decoded) == len(from_memory) == 40
    for f in range(40):
        assert all(a.tobytes() == b.tobytes() for a, b in zip(decoded[f][0], from_memory[f][0])), f"frame {f}: blobs"
        assert decoded[f][1].tobytes() == from_memory[f][1].tobytes(), f"frame {f}: 3D markers"
    env = use_loopback(monkeypatch)
    domain = private_domain() + 5
    rig = take / "rec" / "rig.toml"
    spec = f"dds:domain={domain}?cameras={','.join(CAMERAS)}&fps={FPS:g}&start_ms=20000&wait_ms=5000&loss_ms=10000"
    with irmocap.Session(source=spec, rig=str(rig), predict=False) as s:
        node = start_node(env, f"replay:{take / 'rec'}?preload_mb=50", rig, domain, CAMERAS, "--wait-s", "20", "--paced")
        try:
            published = [[m.copy() for m in fc.markers2d] for fc in s]
        finally:
            output = node.communicate(timeout=30)[0]
    assert node.returncode == 0, output
    assert len(published) == 40
    for f in range(40):
        for k in range(4):
            assert published[f][k].tobytes() == decoded[f][0][k].tobytes(), f"frame {f}, {CAMERAS[k]}: blobs differ"
    # 40 frames of 4 cameras at 320x240 are 12.3 MB.
    refused = CliRunner().invoke(main, ["node", "--source", f"replay:{take / 'rec'}?preload_mb=12", "--rig", str(rig),
                                        "--domain", str(domain)])
    assert refused.exit_code == 1, refused.output
    assert "does not fit in preload_mb=12: its 40 frames of 4 camera(s) are 12.3 MB of pixels" in refused.output
    assert "raise preload_mb" in refused.output and "Traceback" not in refused.output
    bad = CliRunner().invoke(main, ["node", "--source", f"replay:{take / 'rec'}?preload_mb=lots", "--rig", str(rig),
                                    "--domain", str(domain)])
    assert bad.exit_code == 1 and "preload_mb=lots is not a whole number of MB" in bad.output, bad.output
