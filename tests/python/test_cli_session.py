"""`irmocap demo|replay|export|serve|teach|label` on simulator data: help with an example, a normal
run whose output files real readers open, and each bad-input path with its message and exit code."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import irmocap
from irmocap.cli import main
from test_mocap_session import FPS, FRAMES, actor_session  # noqa: F401  (the rendered actor fixture)

ezc3d = pytest.importorskip("ezc3d")


def run(*args, input=None):
    return CliRunner().invoke(main, [str(a) for a in args], input=input, prog_name="irmocap", catch_exceptions=False)


def actor_args(folder):
    return ["--models", folder / "models.toml", "--mocap", folder / "actor.mocap"]


def test_every_command_explains_itself_with_an_example():
    for command in ("demo", "replay", "export", "serve", "teach", "label"):
        result = run(command, "--help")
        assert result.exit_code == 0 and "Example" in result.output, command
    assert "--out" in run("export", "--help").output and "--vrpn" in run("serve", "--help").output


def test_the_installed_command_lists_every_subcommand():
    script = Path(sys.executable).parent / "irmocap"
    out = subprocess.run([str(script), "--help"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0
    for command in ("demo", "replay", "record", "calibrate", "teach", "label", "export", "serve", "config"):
        assert command in out.stdout


def test_replay_reports_models_and_skeleton(actor_session):  # noqa: F811
    folder, _, _ = actor_session
    result = run("replay", folder / "rec", *actor_args(folder))
    assert result.exit_code == 0, result.output
    assert re.search(rf"^\s*frames\s+│\s+{FRAMES}\s*$", result.output, re.MULTILINE), result.output
    assert "model vest found" in result.output and "skeleton complete" in result.output
    assert "100.0 %" in result.output
    short = run("replay", folder / "rec", "--frames", 5)
    assert short.exit_code == 0 and "3D markers per frame" in short.output


def test_replay_bad_input(actor_session, tmp_path):  # noqa: F811
    folder, _, _ = actor_session
    missing = run("replay", tmp_path / "nothing")
    assert missing.exit_code == 1 and "nothing does not exist" in missing.output
    no_models = run("replay", folder / "rec", "--mocap", folder / "actor.mocap")
    assert no_models.exit_code == 2 and "--mocap needs --models" in no_models.output
    gone = run("replay", folder / "rec", "--models", tmp_path / "models.toml")
    assert gone.exit_code == 1 and "--models" in gone.output and "does not exist" in gone.output
    assert run("replay", folder / "rec", "--speed", 0).exit_code == 2


def test_every_command_taking_a_session_says_which_mistake_the_path_is(tmp_path):
    """A path that does not exist, a file, a folder without session.toml: each named as what it is,
    by every command that takes a SESSION folder, with exit code 1 (never "not a recorded session"
    for a path that is not there)."""
    irmocap.SyntheticActor().config().save(tmp_path / "actor.mocap")
    irmocap.save_models(tmp_path / "models.toml", irmocap.SyntheticActor().models())
    irmocap.thesis_rig(2).save(tmp_path / "rig.toml")
    actor = ["--models", tmp_path / "models.toml", "--mocap", tmp_path / "actor.mocap"]
    commands = {
        "replay": ["replay", "{}"],
        "export": ["export", "{}", *actor, "--out", tmp_path / "out.trc"],
        "serve": ["serve", "{}", *actor, "--vmc", "127.0.0.1:39999"],
        "teach": ["teach", "{}", "--list"],
        "calibrate wand": ["calibrate", "wand", "{}", "--wand-mm", 500, "--out", tmp_path / "wand.toml"],
        "calibrate floor": ["calibrate", "floor", "{}", "--rig", tmp_path / "rig.toml"],
        "calibrate check": ["calibrate", "check", "{}", "--rig", tmp_path / "rig.toml", "--wand-mm", 500],
        "mask": ["mask", "{}", "--out", tmp_path / "masked.toml"],
        "ui": ["ui", "{}"],
    }
    (tmp_path / "notes.txt").write_text("not a session")
    (tmp_path / "empty").mkdir()
    cases = {tmp_path / "nowhere": ["nowhere does not exist"],
             tmp_path / "notes.txt": ["notes.txt is", "not a folder"],
             tmp_path / "empty": ["empty", "session.toml"]}
    for name, args in commands.items():
        for path, expected in cases.items():
            result = run(*[path if a == "{}" else a for a in args])
            assert result.exit_code == 1, (name, path, result.output)
            line = " ".join(result.output.split())
            assert all(e in line for e in expected), (name, path, result.output)
            assert "Traceback" not in result.output
            if path.name == "nowhere":
                assert "not a recorded session" not in line, (name, result.output)
    assert not (tmp_path / "out.trc").exists() and not (tmp_path / "wand.toml").exists()


def test_export_writes_every_format_readers_open(actor_session, tmp_path):  # noqa: F811
    folder, _, _ = actor_session
    outs = [tmp_path / f"take.{ext}" for ext in ("c3d", "trc", "csm", "bvh", "raw")]
    args = [a for out in outs for a in ("--out", out)]
    result = run("export", folder / "rec", *actor_args(folder), *args, "--count", 30)
    assert result.exit_code == 0, result.output
    assert "BVH is in cm: in Blender import with Scale 0.01 and 'Update Scene FPS'" in result.output
    no_bvh = run("export", folder / "rec", *actor_args(folder), "--out", tmp_path / "only.trc")
    assert no_bvh.exit_code == 0 and "BVH is in cm" not in no_bvh.output
    c3d = ezc3d.c3d(str(outs[0]))
    assert c3d["data"]["points"].shape[2] == FRAMES
    assert "head:front_left" in [label.strip() for label in c3d["parameters"]["POINT"]["LABELS"]["value"]]
    trc = irmocap.read_trc(outs[1])
    assert trc["positions_mm"].shape == (FRAMES, 20, 3) and trc["rate_hz"] == FPS
    assert irmocap.read_csm(outs[2])["positions_mm"].shape == (FRAMES, 20, 3)
    assert outs[3].read_text().startswith("HIERARCHY") and f"Frames: {FRAMES}" in outs[3].read_text()
    assert irmocap.read_raw(outs[4]).shape == (30, 20, 3)  # the record count asked for
    np.testing.assert_allclose(irmocap.read_raw(outs[4]), trc["positions_mm"][:30], atol=1e-3)
    again = run("export", folder / "rec", *actor_args(folder), "--out", outs[1])
    assert again.exit_code == 1 and "exists" in again.output and "--overwrite" in again.output


def test_export_bad_input(actor_session, tmp_path):  # noqa: F811
    folder, _, _ = actor_session
    wrong = run("export", folder / "rec", *actor_args(folder), "--out", tmp_path / "take.xyz")
    assert wrong.exit_code == 2 and "unknown format '.xyz'" in wrong.output
    no_actor = run("export", folder / "rec", "--out", tmp_path / "take.bvh")
    assert no_actor.exit_code == 2 and "--mocap" in no_actor.output
    too_many = run("export", folder / "rec", *actor_args(folder), "--out", tmp_path / "t.raw", "--count", 10**9)
    assert too_many.exit_code == 2 and "memory budget" in too_many.output
    assert not (tmp_path / "t.raw").exists()


def test_serve_streams_and_reports(actor_session):  # noqa: F811
    folder, _, _ = actor_session
    # VMC to a port nobody listens on: UDP needs no receiver, the summary counts what was sent.
    result = run("serve", folder / "rec", *actor_args(folder), "--vmc", "127.0.0.1:39999", "--speed", 20)
    assert result.exit_code == 0, result.output
    assert "vmc" in result.output and f"served {FRAMES} frames" in result.output
    assert run("serve", folder / "rec", *actor_args(folder)).exit_code == 2  # no output chosen
    missing = run("serve", folder / "rec", "--models", folder / "none.toml", "--vmc", "127.0.0.1:39999")
    assert missing.exit_code == 1 and "does not exist" in missing.output
    bad = run("serve", folder / "rec", *actor_args(folder), "--vmc", "localhost:99999")
    assert bad.exit_code == 2 and "HOST:PORT" in bad.output


@pytest.fixture(scope="module")
def tpose_session(tmp_path_factory):
    actor = irmocap.SyntheticActor()
    pose = actor.pose("tpose", 0.0)
    folder = tmp_path_factory.mktemp("tpose")
    positions = np.repeat(pose["markers_mm"][None], 3, axis=0)
    # Four cameras around the actor: every marker of the T-pose is seen without ghosts.
    irmocap.render_session(folder / "rec", irmocap.ring_rig(4), positions, FPS, marker_names=pose["labels"])
    return folder, actor


def test_teach_the_initial_pose_from_a_session(tpose_session, actor_session, tmp_path):  # noqa: F811
    folder, actor = tpose_session
    models, mocap = tmp_path / "models.toml", tmp_path / "actor.mocap"
    result = run("teach", folder / "rec", "--models", models, "--mocap", mocap, "--frame", 1)
    assert result.exit_code == 0, result.output
    assert [m.name for m in irmocap.load_models(models)] == ["head", "vest"]
    taught = irmocap.MocapConfig.load(mocap)
    assert taught.left.elbow_wrist_mm == pytest.approx(actor.config().left.elbow_wrist_mm, abs=3.0)
    # The taught actor replays the walking session with a complete skeleton.
    walk, _, _ = actor_session
    replay = run("replay", walk / "rec", "--models", models, "--mocap", mocap)
    assert replay.exit_code == 0 and "skeleton complete" in replay.output
    exists = run("teach", folder / "rec", "--models", models, "--mocap", mocap)
    assert exists.exit_code == 1 and "exists" in exists.output


def test_teach_one_model_from_chosen_markers(tpose_session, tmp_path):
    folder, _ = tpose_session
    listing = run("teach", folder / "rec", "--list")
    assert listing.exit_code == 0 and "x mm" in listing.output
    models = tmp_path / "tools.toml"
    result = run("teach", folder / "rec", "--model", "wand", "--markers", "0,1,2,3", "--models", models)
    assert result.exit_code == 0, result.output
    (wand,) = irmocap.load_models(models)
    assert wand.name == "wand" and len(wand.markers_mm) == 4
    duplicate = run("teach", folder / "rec", "--model", "wand", "--markers", "0,1,2", "--models", models)
    assert duplicate.exit_code == 1 and "already has a model 'wand'" in duplicate.output
    for markers in ("0,1", "0,0,1", "0,1,999", "a,b,c"):
        bad = run("teach", folder / "rec", "--model", "x", "--markers", markers, "--models", models)
        assert bad.exit_code == 2, markers
    assert run("teach", folder / "rec", "--frame", 99, "--list").exit_code == 2
    assert run("teach", folder / "rec", "--model", "x", "--models", models).exit_code == 2  # no --markers


def test_label_an_unlabeled_c3d_trial(tmp_path):
    actor = irmocap.SyntheticActor()
    poses = [actor.pose("walking", f / 100.0) for f in range(40)]
    order = np.random.default_rng(5).permutation(len(poses[0]["labels"]))
    points = np.stack([p["markers_mm"][order] for p in poses])
    trial = tmp_path / "unlabeled.c3d"
    irmocap.write_c3d(trial, [f"U{i}" for i in range(points.shape[1])], points, 100.0)
    models, mocap = tmp_path / "models.toml", tmp_path / "actor.mocap"
    irmocap.save_models(models, actor.models())
    actor.config().save(mocap)
    out = tmp_path / "labelled.trc"
    result = run("label", trial, "--models", models, "--mocap", mocap, "--out", out)
    assert result.exit_code == 0, result.output
    assert "skeleton fitted" in result.output and "100.0 %" in result.output
    labelled = irmocap.read_trc(out)
    assert labelled["labels"] == list(irmocap.JOINT_NAMES) and labelled["rate_hz"] == 100.0
    truth = np.stack([p["truth_mm"] for p in poses])
    wrist = irmocap.JOINT_NAMES.index("l_wrist")
    assert np.nanmax(np.linalg.norm(labelled["positions_mm"][:, wrist] - truth[:, wrist], axis=1)) < 5.0
    bvh = run("label", trial, "--models", models, "--mocap", mocap, "--out", tmp_path / "labelled.bvh")
    assert bvh.exit_code == 0 and (tmp_path / "labelled.bvh").read_text().startswith("HIERARCHY")
    assert "BVH is in cm: in Blender import with Scale 0.01 and 'Update Scene FPS'" in bvh.output
    assert "BVH is in cm" not in result.output  # the TRC
    # Bad input.
    assert run("label", tmp_path / "none.c3d", "--models", models, "--mocap", mocap, "--out", out).exit_code == 1
    wrong = run("label", models, "--models", models, "--mocap", mocap, "--out", tmp_path / "x.trc")
    assert wrong.exit_code == 2 and "not a C3D or TRC" in wrong.output
    assert run("label", trial, "--models", models, "--mocap", mocap, "--out", out).exit_code == 1  # exists
    assert run("label", trial, "--models", models, "--mocap", mocap, "--out", tmp_path / "x.png").exit_code == 2
    broken = tmp_path / "broken.c3d"
    broken.write_bytes(b"not a c3d file at all" * 10)
    bad = run("label", broken, "--models", models, "--mocap", mocap, "--out", tmp_path / "y.trc")
    assert bad.exit_code == 1 and "broken.c3d" in bad.output


def summary_value(output: str, quantity: str) -> str:
    match = re.search(rf"^\s*{re.escape(quantity)}\s+│\s+(.+?)\s*$", output, re.MULTILINE)
    assert match, output
    return match.group(1)


def test_label_feeds_and_counts_only_the_markers_of_a_trial_with_model_outputs(tmp_path):
    """A C3D whose POINT:ANGLES lists three angle points: they are neither fitted nor counted."""
    actor = irmocap.SyntheticActor()
    markers = np.stack([actor.pose("walking", f / 100.0)["markers_mm"] for f in range(30)])
    angles = np.tile([[12.0, -3.0, 40.0], [5.0, 1.0, -2.0], [60.0, 0.5, 8.0]], (30, 1, 1))  # degrees, not mm
    points = np.concatenate([markers, angles], axis=1)
    labels = [f"U{i}" for i in range(markers.shape[1])] + ["knee flexion", "hip flexion", "ankle flexion"]
    kinds = ["marker"] * markers.shape[1] + ["angle"] * 3
    trial = tmp_path / "with_angles.c3d"
    irmocap.write_c3d(trial, labels, points, 100.0, point_kinds=kinds)
    models, mocap = tmp_path / "models.toml", tmp_path / "actor.mocap"
    irmocap.save_models(models, actor.models())
    actor.config().save(mocap)
    result = run("label", trial, "--models", models, "--mocap", mocap, "--out", tmp_path / "out.trc")
    assert result.exit_code == 0, result.output
    assert summary_value(result.output, "markers fed per frame (max)") == str(markers.shape[1])
    assert summary_value(result.output, "model outputs left out") == "3"
    assert "left out 3 (3 angle) model outputs" in " ".join(result.output.split())
    assert summary_value(result.output, "skeleton fitted") == "100.0 %"
    only_angles = tmp_path / "only_angles.c3d"
    irmocap.write_c3d(only_angles, labels[-3:], angles, 100.0, point_kinds=["angle"] * 3)
    none = run("label", only_angles, "--models", models, "--mocap", mocap, "--out", tmp_path / "none.trc")
    assert none.exit_code == 1 and "holds no markers" in none.output and not (tmp_path / "none.trc").exists()


def test_label_a_vicon_plug_in_gait_trial_counts_35_markers_not_193(tmp_path):
    """The issue's trial: 35 Plug-in-Gait markers and 158 model outputs (angles, forces, moments,
    powers, segment points, centre of mass) stored as points."""
    from irmocap import plug_in_gait
    from irmocap.labelled_trial import read_labelled_trial
    real = Path(__file__).resolve().parents[3] / "shared/data/real"
    static_path, walk = real / "PiG_Calibration-FlatFoot-One.c3d", real / "PiG_Motion-FlatFoot-One.c3d"
    if not static_path.is_file() or not walk.is_file():
        pytest.skip(f"{real} has no Plug-in-Gait trials")
    static = read_labelled_trial(static_path)
    columns = [static.labels.index(m) for m in plug_in_gait.MARKERS]
    models_list, config = plug_in_gait.teach_from_static(plug_in_gait.MARKERS, static.positions_mm[0][columns])
    models, mocap = tmp_path / "models.toml", tmp_path / "subject.mocap"
    irmocap.save_models(models, models_list)
    config.save(mocap)
    result = run("label", walk, "--models", models, "--mocap", mocap, "--out", tmp_path / "walk.bvh")
    assert result.exit_code == 0, result.output
    assert summary_value(result.output, "markers fed per frame (max)") == "35"
    assert summary_value(result.output, "model outputs left out") == "158"
    assert ("left out 158 (76 segment, 26 angle, 20 force, 18 moment, 16 power, 2 centre of mass) model outputs"
            in " ".join(result.output.split()))
    fitted = float(summary_value(result.output, "skeleton fitted").split()[0])
    assert fitted > 90.0, result.output


def test_demo_runs_the_sample_session(tmp_path):
    result = run("demo", "--session", tmp_path / "walk", "--every", 100)
    assert result.exit_code == 0, result.output
    assert "summary" in result.output and "3D error vs truth" in result.output
    assert run("demo", "--cameras", 1).exit_code == 2


def test_the_readme_path_from_the_actor_demo_to_a_bvh(tmp_path):
    """README: `irmocap demo --actor` leaves a take with the actor's models and configuration, which
    `irmocap export` turns into a BVH (the same files `irmocap ui` takes); every frame's skeleton is
    complete and its joints lie on the simulated body's."""
    folder = tmp_path / "actor"
    result = run("demo", "--actor", "--session", folder, "--every", 100)
    assert result.exit_code == 0, result.output
    assert "complete skeletons       216 (100 %)" in result.output, result.output
    rms = float(result.output.split("joints vs truth          RMS ")[1].split(" mm")[0])
    assert rms < 2.0, result.output
    assert (folder / "models.toml").exists() and (folder / "actor.mocap").exists()
    assert f"irmocap ui {folder} --models" in result.output
    exported = run("export", folder, *actor_args(folder), "--out", tmp_path / "walk.bvh")
    assert exported.exit_code == 0, exported.output
    text = (tmp_path / "walk.bvh").read_text()
    assert text.startswith("HIERARCHY\nROOT humanoidroot") and "Frames: 216" in text
    # Replayed again: the take and the actor files are kept, not rendered over.
    stamp = (folder / "models.toml").stat().st_mtime_ns
    assert run("demo", "--actor", "--session", folder, "--every", 100).exit_code == 0
    assert (folder / "models.toml").stat().st_mtime_ns == stamp
    # Another session folder is not written into.
    other = tmp_path / "other"
    other.mkdir()
    (other / "session.toml").write_text('format = "irmocap.session/1"\n')
    refused = run("demo", "--actor", "--session", other)
    assert refused.exit_code == 1 and "not the actor demo's" in refused.output, refused.output
    assert sorted(p.name for p in other.iterdir()) == ["session.toml"]
