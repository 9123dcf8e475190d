"""Issue 20: several actors and props on every live protocol. Two synthetic actors walk side by
side (1 m apart) and a stick (a prop: a model of no actor) moves between them, rendered for the
thesis' three cameras and replayed. The Session tracks the prop beside the actors; `irmocap serve
--actor a=... --actor b=... --models props.toml` streams them, and clients we did not write receive
every actor's skeleton and the prop: OptiTrack's natnetsdk (NatNet unicast), the VRPN client in
motioncapture, python-osc (VMC: one avatar per actor, actor k at PORT + k) and pylsl (a skeleton
stream per actor)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import irmocap
from irmocap import simulate
from irmocap.lsl import loopback_config
from irmocap.cli import main
from net_helpers import run_in_network_namespace
from duet_scene import models_of_b, shift_back_of_b
from test_multi_actor_session import APART_MM, FPS

FRAMES = 40
ROOT = irmocap.JOINT_NAMES.index("humanoidroot")  # the root bone (NatNet) and Hips (VMC)
# The stick: four markers, no two distances alike, moving and turning between the two actors.
STICK_MM = np.array([[0.0, 0.0, 0.0], [160.0, 0.0, 0.0], [30.0, 90.0, 0.0], [60.0, 20.0, 110.0]])


def stick_markers(f: int) -> np.ndarray:
    angle = 0.02 * f
    turn = np.array([[math.cos(angle), -math.sin(angle), 0.0], [math.sin(angle), math.cos(angle), 0.0],
                     [0.0, 0.0, 1.0]])
    return STICK_MM @ turn.T + np.array([-300.0 + 6.0 * f, -60.0, 1300.0])


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    """The folder with rec/, a.toml, a.mocap, b.toml, b.mocap and props.toml (the stick)."""
    a = irmocap.SyntheticActor(start_mm=(-500.0, -APART_MM / 2, 0.0))
    b = irmocap.SyntheticActor(start_mm=(-500.0, APART_MM / 2, 0.0))
    vest = b.models()[1]
    positions = []
    for f in range(FRAMES):
        pa, pb = a.pose("walking", f / FPS), b.pose("walking", f / FPS)
        positions.append(np.vstack([pa["markers_mm"], shift_back_of_b(pb["markers_mm"], pb["labels"], vest),
                                    stick_markers(f)]))
    return write_scene(tmp_path_factory.mktemp("duet_stick"), a, b, pa["labels"], pb["labels"], positions)


def write_scene(folder: Path, a, b, labels_a: list[str], labels_b: list[str], positions: list) -> Path:
    """folder/rec (a's markers, b's, the stick's, rendered for three cameras), a.toml, a.mocap,
    b.toml, b.mocap and props.toml (the stick)."""
    labels = ([f"a:{label}" for label in labels_a] + [f"b:{label}" for label in labels_b]
              + [f"stick:{i}" for i in range(len(STICK_MM))])
    irmocap.render_session(folder / "rec", simulate.thesis_rig(3), np.stack(positions), FPS, marker_names=labels)
    irmocap.save_models(folder / "a.toml", a.models())
    irmocap.save_models(folder / "b.toml", models_of_b(b))
    irmocap.save_models(folder / "props.toml", [irmocap.RigidModel("stick", STICK_MM - STICK_MM.mean(axis=0))])
    a.config().save(folder / "a.mocap")
    b.config().save(folder / "b.mocap")
    return folder


def actors_of(folder: Path) -> list:
    return [("a", folder / "a.toml", folder / "a.mocap"), ("b", folder / "b.toml", folder / "b.mocap")]


def test_session_tracks_the_prop_beside_the_actors_on_markers_no_actor_took(scene) -> None:
    found = 0
    with irmocap.Session(source=f"replay:{scene / 'rec'}", actors=actors_of(scene), models=scene / "props.toml") as s:
        assert [m.name for m in s.models] == ["a:head", "a:vest", "b:head", "b:vest", "stick"]
        d = s.stream_description
        assert d.rigid_bodies == ["a:head", "a:vest", "b:head", "b:vest", "stick"]
        assert d.skeleton_names == ["a", "b"] and d.skeleton_name == "a"
        for fc in s:
            assert list(fc.models) == ["a:head", "a:vest", "b:head", "b:vest", "stick"]
            assert list(fc.skeletons) == ["a", "b"]
            stick = fc.models["stick"]
            if not stick.found:
                continue
            found += 1
            np.testing.assert_allclose(stick.position_mm, stick_markers(fc.index).mean(axis=0), atol=3.0)
            taken = {int(p) for p in stick.point_of_marker if p >= 0}
            for name in ("a", "b"):
                assert not taken & points_of_actor(fc, name), f"frame {fc.index}: a stick marker in actor {name}"
    assert found >= FRAMES - 2, f"the stick found in {found} of {FRAMES} frames"


def test_a_prop_is_never_found_on_markers_an_actor_took(scene) -> None:
    # A prop laid out like both actors' caps: the caps' markers are the actors', so it is never found
    # on them (offered the actors' markers, it would be found on a cap every frame).
    cap = irmocap.load_models(scene / "a.toml")[0]
    spare = irmocap.RigidModel("spare_cap", cap.markers_mm, cap.tolerance_mm, cap.position_marker, cap.marker_names)
    with irmocap.Session(source=f"replay:{scene / 'rec'}", actors=actors_of(scene), models=[spare]) as s:
        found = [fc.models["spare_cap"].found for fc in s if fc.models["a:head"].found and fc.models["b:head"].found]
    assert len(found) >= FRAMES - 2 and not any(found)


def test_props_need_no_actor_file_and_a_mocap_beside_actors_is_refused(scene) -> None:
    with pytest.raises(ValueError, match="either actors or models \\+ mocap"):
        irmocap.Session(source=f"replay:{scene / 'rec'}", actors=actors_of(scene), mocap=scene / "a.mocap",
                        models=scene / "props.toml")
    result = CliRunner().invoke(main, ["serve", str(scene / "rec"), "--actor", f"a={scene / 'a.toml'},{scene / 'a.mocap'}",
                                       "--mocap", str(scene / "a.mocap"), "--natnet"], catch_exceptions=False)
    assert result.exit_code == 2 and "not both" in result.output and "props" in result.output


@pytest.fixture(scope="module")
def served(scene, tmp_path_factory):
    """What each client received from `irmocap serve` with two actors and the stick, and what the
    session computes for every frame (net_actors_run.py)."""
    config = loopback_config(tmp_path_factory.mktemp("lsl") / "lsl.cfg")
    return run_in_network_namespace("net_actors_run.py", scene, config, timeout=150, result_prefix="RESULT ")


def expected_frames(served) -> dict:
    return {f["frame"]: f for f in served["expected"]}


Y_UP_FROM_Z_UP = np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]])  # NatNet's default axes
UNITY_FROM_WORLD = np.array([[1.0, 0, 0], [0, 0, 1], [0, 1, 0]])  # VMC's


@pytest.mark.parametrize("client", ["natnet", "natnet_pypi"])  # natnetsdk (OptiTrack's sample), natnet (PyPI)
def test_natnet_clients_get_every_actor_s_skeleton_and_every_rigid_body(served, client) -> None:
    natnet = served[client]
    expected = expected_frames(served)
    bodies = ["a:head", "a:vest", "b:head", "b:vest", "stick"]
    assert natnet["descriptions"], f"{client} received no data descriptions"
    d = natnet["descriptions"][-1]
    assert [name for name, _, _ in d["rigid_bodies"]] == bodies
    assert [i for _, i, _ in d["rigid_bodies"]] == [1, 2, 3, 4, 5]
    # One skeleton description per actor, ids after the rigid bodies', 20 bones each.
    assert [(name, i, n) for name, i, n in d["skeletons"]] == [("a", 6, 20), ("b", 7, 20)]
    assert len(natnet["frames"]) >= 20, f"{client} parsed {len(natnet['frames'])} frames"
    stick_seen = hips_checked = 0
    for frame in natnet["frames"]:
        want = expected[frame["frame"]]
        if "bytes_parsed" in frame:
            assert frame["bytes_parsed"] == frame["packet_size"] - 4, "parsed up to the end-of-data tag"
        assert [b[0] for b in frame["rigid_bodies"]] == [1, 2, 3, 4, 5]
        for (body_id, position, tracked), name in zip(frame["rigid_bodies"], bodies):
            found, position_mm = want["models"][name]
            assert tracked == found, (frame["frame"], name)
            if found:
                np.testing.assert_allclose(position, Y_UP_FROM_Z_UP @ np.array(position_mm) / 1000, atol=1e-6)
        stick_seen += frame["rigid_bodies"][4][2]
        # Both skeletons, each with its own bone ids; the root bone is the actor's hips in the world.
        assert [s[0] for s in frame["skeletons"]] == [6, 7]
        for (skeleton_id, root_id, root), name in zip(frame["skeletons"], ("a", "b")):
            assert root_id == (skeleton_id << 16) | (ROOT + 1)
            if want["hips_mm"][name] is not None:
                np.testing.assert_allclose(root, Y_UP_FROM_Z_UP @ np.array(want["hips_mm"][name]) / 1000, atol=1e-6)
                hips_checked += 1
    assert stick_seen >= len(natnet["frames"]) - 3
    assert hips_checked >= 2 * len(natnet["frames"]) - 4


def test_vrpn_client_gets_a_tracker_per_actor_and_per_prop(served) -> None:
    vrpn = served["vrpn"]
    expected = served["expected"]
    names = {sample[0] for sample in vrpn["samples"]}
    assert names == {"a:head", "a:vest", "b:head", "b:vest", "stick", "a", "b"}, vrpn["stderr"]
    for name, position_m, _ in vrpn["samples"]:
        got = np.array(position_m) * 1000
        if name in ("a", "b"):
            # motioncapture keeps one pose per tracker (its last sensor's): one of that actor's joints.
            joints = np.array([j for f in expected for j in f["joints_mm"][name] if j is not None])
        else:
            joints = np.array([f["models"][name][1] for f in expected if f["models"][name][0]])
        assert np.min(np.linalg.norm(joints - got, axis=1)) < 0.01, (name, got.tolist())
    # The two actors' trackers are told apart: a's samples are a's joints, never b's (1 m away).
    for name, other in (("a", "b"), ("b", "a")):
        others = np.array([j for f in expected for j in f["joints_mm"][other] if j is not None])
        for sample in [s for s in vrpn["samples"] if s[0] == name]:
            assert np.min(np.linalg.norm(others - np.array(sample[1]) * 1000, axis=1)) > 100.0


def test_vmc_sends_each_actor_to_its_own_avatar_port_with_the_prop(served) -> None:
    expected = expected_frames(served)
    for port_offset, name in enumerate(("a", "b")):
        bundles = served["vmc"][str(port_offset)]
        assert len(bundles) >= 20, f"port +{port_offset}: {len(bundles)} bundles"
        hips_checked = stick_checked = 0
        for bundle in bundles:
            want = expected[bundle["frame"]]
            assert bundle["actor"] == name
            if bundle["hips"] is not None:
                np.testing.assert_allclose(bundle["hips"], UNITY_FROM_WORLD @ np.array(want["hips_mm"][name]) / 1000,
                                           atol=1e-4)
                hips_checked += 1
            found, stick_mm = want["models"]["stick"]
            assert ("stick" in bundle["trackers"]) == found
            if found:
                np.testing.assert_allclose(bundle["trackers"]["stick"], UNITY_FROM_WORLD @ np.array(stick_mm) / 1000,
                                           atol=1e-4)
                stick_checked += 1
            assert sorted(bundle["trackers"]) == sorted(m for m, (f, _) in want["models"].items() if f)
        assert hips_checked >= len(bundles) - 2 and stick_checked >= len(bundles) - 3


def test_lsl_has_a_skeleton_stream_per_actor(served) -> None:
    lsl = served["lsl"]
    expected = expected_frames(served)
    assert lsl["skeleton_streams"] == {"irmocap skeleton a": "a", "irmocap skeleton b": "b"}
    for name in ("a", "b"):
        samples = lsl["samples"][name]
        assert len(samples) >= 20, f"{name}: {len(samples)} samples"
        for sample in samples:
            want = expected[int(sample[0])]
            got = np.array(sample[2:]).reshape(20, 7)[:, :3]
            joints = want["joints_mm"][name]
            for j in range(20):
                if joints[j] is not None:
                    np.testing.assert_allclose(got[j], joints[j], atol=1e-6)
    models = lsl["models"]
    assert models["channels"][2:10] == [f"a:head_{c}" for c in ("tracked", "x", "y", "z", "qw", "qx", "qy", "qz")]
    assert models["channels"][-8] == "stick_tracked"
    for sample in models["samples"]:
        found, stick_mm = expected[int(sample[0])]["models"]["stick"]
        assert sample[-8] == float(found)
        if found:
            np.testing.assert_allclose(sample[-7:-4], stick_mm, atol=1e-6)


def test_stream_descriptions_of_several_actors_and_what_they_refuse() -> None:
    d = irmocap.StreamDescription(["cap", "stick"], skeletons=["ann", "bob"])
    assert d.skeleton_name == "ann" and d.skeleton_names == ["ann", "bob"]
    assert irmocap.StreamDescription(["cap"], skeletons=[]).skeleton_names == []
    assert irmocap.StreamDescription(["cap"]).skeleton_names == ["actor"]  # one actor, as always
    assert irmocap.describe_stream([], skeletons=["ann", "bob"]).skeleton_names == ["ann", "bob"]
    # VRPN: a tracker per actor after the models' trackers.
    assert irmocap.VrpnServer(d, port=0).device_names == ["cap", "stick", "ann", "bob", "irmocap"]
    with pytest.raises(ValueError, match="two skeletons are called 'ann'"):
        irmocap.VrpnServer(irmocap.StreamDescription(["cap"], skeletons=["ann", "ann"]), port=0)
    with pytest.raises(ValueError, match="two devices are named 'stick'"):
        irmocap.VrpnServer(irmocap.StreamDescription(["stick"], skeletons=["ann", "stick"]), port=0)
    # VMC: one port per actor from the target's.
    with pytest.raises(ValueError, match="the ports 65535 to 65536"):
        irmocap.VmcServer(d, port=65535)
    server = irmocap.NatNetServer(d, multicast_group=None)
    with pytest.raises(ValueError, match="either joints_mm .* or skeletons"):
        server.publish(1, 0, joints_mm=np.zeros((20, 3)), skeletons=[(np.zeros((20, 3)), None)])


def test_export_and_batch_carry_the_props_beside_the_actors(scene, tmp_path) -> None:
    import ezc3d

    from irmocap.batches import plan_batch

    actor_options = [f"--actor=a={scene / 'a.toml'},{scene / 'a.mocap'}", f"--actor=b={scene / 'b.toml'},{scene / 'b.mocap'}"]
    result = CliRunner().invoke(main, ["export", str(scene / "rec"), *actor_options, "--models", str(scene / "props.toml"),
                                       "--out", str(tmp_path / "duet.c3d")], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    assert "model stick found" in result.output
    labels = ezc3d.c3d(str(tmp_path / "duet.c3d"))["parameters"]["POINT"]["LABELS"]["value"]
    assert [label for label in labels if label.startswith("stick:")] == ["stick:M1", "stick:M2", "stick:M3", "stick:M4"]
    assert "a:head:front_left" in labels and "b:skullbase" in labels
    (plan,) = plan_batch("export", [scene / "rec"], tmp_path / "batch", formats=["c3d"], actors=actors_of(scene),
                         models=scene / "props.toml")
    assert plan.arguments[plan.arguments.index("--models") + 1] == str(scene / "props.toml")
    with pytest.raises(ValueError, match="not both"):
        plan_batch("export", [scene / "rec"], tmp_path / "batch", formats=["c3d"], actors=actors_of(scene),
                   models=scene / "props.toml", mocap=scene / "a.mocap")


def test_a_prop_that_could_be_taken_for_an_actors_model_is_warned_about(scene, tmp_path) -> None:
    # The stick is like no actor's model: no warning names it. A spare cap laid out like the actors'
    # caps could be taken for one: the Session says so, and every command with --actor prints it.
    with irmocap.Session(source=f"replay:{scene / 'rec'}", actors=actors_of(scene),
                         models=str(scene / "props.toml")) as s:
        assert not [w for w in s.model_warnings if "prop" in w], s.model_warnings
    cap = irmocap.load_models(scene / "a.toml")[0]
    spare = irmocap.RigidModel("spare_cap", cap.markers_mm, cap.tolerance_mm, cap.position_marker, cap.marker_names)
    with irmocap.Session(source=f"replay:{scene / 'rec'}", actors=actors_of(scene), models=[spare]) as s:
        warned = [w for w in s.model_warnings if w.startswith("prop 'spare_cap'")]
    assert warned and "head" in warned[0], warned
    irmocap.save_models(tmp_path / "spare.toml", [spare])
    result = CliRunner().invoke(main, ["replay", str(scene / "rec"), f"--actor=a={scene / 'a.toml'},{scene / 'a.mocap'}",
                                       f"--actor=b={scene / 'b.toml'},{scene / 'b.mocap'}", "--models",
                                       str(tmp_path / "spare.toml")], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    assert "warning: prop 'spare_cap'" in result.output


@pytest.fixture(scope="module")
def handover(tmp_path_factory):
    """Two actors 700 mm apart, hands nearly touching; the stick goes from a's left hand to b's
    right one (80 mm below the hands) over frames 10 to 30. (folder, stick centre per frame, truth)."""
    a = irmocap.SyntheticActor(start_mm=(-500.0, -350.0, 0.0))
    b = irmocap.SyntheticActor(start_mm=(-500.0, 350.0, 0.0))
    vest = b.models()[1]
    positions, centres, truth = [], [], {"a": [], "b": []}
    for f in range(FRAMES):
        pa, pb = a.pose("walking", f / FPS), b.pose("walking", f / FPS)
        ma, mb = np.asarray(pa["markers_mm"]), shift_back_of_b(np.asarray(pb["markers_mm"]), pb["labels"], vest)
        s = min(max((f - 10) / 20.0, 0.0), 1.0)
        hand = (1 - s) * ma[pa["labels"].index("l_wrist")] + s * mb[pb["labels"].index("r_wrist")]
        centre = hand + np.array([0.0, 0.0, -80.0])
        positions.append(np.vstack([ma, mb, STICK_MM - STICK_MM.mean(axis=0) + centre]))
        centres.append(centre)
        truth["a"].append(pa["truth_mm"])
        truth["b"].append(pb["truth_mm"])
    folder = write_scene(tmp_path_factory.mktemp("handover"), a, b, pa["labels"], pb["labels"], positions)
    return folder, np.stack(centres), {k: np.stack(v) for k, v in truth.items()}


def test_a_prop_handed_from_one_actor_to_the_other_keeps_every_identity(handover) -> None:
    """The stick passes from a's hand to b's: it stays the stick (found where it is), never takes an
    actor's marker, no actor takes one of its markers, and both skeletons are what they are without
    the stick in the session, frame by frame."""
    folder, centres, _ = handover
    def skeletons(**props):
        with irmocap.Session(source=f"replay:{folder / 'rec'}", actors=actors_of(folder), **props) as s:
            return [(fc.index, {name: fc.skeleton_fits[name].skeleton.positions_mm for name in ("a", "b")},
                     fc.models.get("stick"), {name: points_of_actor(fc, name) for name in ("a", "b")}) for fc in s]
    with_stick, without = skeletons(models=folder / "props.toml"), skeletons()
    assert len(with_stick) == len(without) == FRAMES
    found = 0
    for (f, joints, stick, points), (_, alone, _, _) in zip(with_stick, without):
        for name in ("a", "b"):
            np.testing.assert_array_equal(joints[name], alone[name], err_msg=f"frame {f}, actor {name}")
        if stick.found:
            found += 1
            np.testing.assert_allclose(stick.position_mm, centres[f], atol=3.0)
            taken = {int(p) for p in stick.point_of_marker if p >= 0}
            assert not taken & (points["a"] | points["b"]), f"frame {f}: a stick marker in an actor"
    assert found >= FRAMES - 2, f"the stick found in {found} of {FRAMES} frames"


def points_of_actor(fc, name: str) -> set[int]:
    fit = fc.skeleton_fits[name]
    points = set(fit.labels.values())
    for model_name, match in fc.models.items():
        if model_name.startswith(f"{name}:") and match.found:
            points |= {int(p) for p in match.point_of_marker if p >= 0}
    return points
