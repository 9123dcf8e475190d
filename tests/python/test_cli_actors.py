"""Issue 20: --actor NAME=models.toml,actor.mocap on `irmocap ui`, `label` and `teach`.

ui: the studio runs the session with every actor (its state names them and each one's
configuration). label: a trial of two people (unlabelled markers) gives each actor's joints as
"NAME:joint" (Vicon's subject prefixes), or one BVH per actor. teach: a static of two subjects,
labelled "Anna:LASI" / "Bo:LASI" as Vicon writes them, gives one models.toml and .mocap per
subject, the same as each subject's own static would. Bad input: one sentence, exit code 1 or 2.

The two subjects are real (../shared/data/real): the Plug-in-Gait static and walk of
PiG_*-FlatFoot-One and the children's set of HC033A01 / HC033A22, placed 3 m apart in x."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import irmocap
from duet_scene import actor_args, duet_poses, models_of_b, write_duet
from irmocap.cli import main
from irmocap.labelled_trial import read_labelled_trial, static_frame
from irmocap.ui.access import TOKEN_HEADER

REAL = Path(__file__).resolve().parents[3] / "shared/data/real"
FPS = 60.0
BO_SHIFT_MM = np.array([3000.0, 0.0, 0.0])


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args], prog_name="irmocap", catch_exceptions=False)


def one_sentence_error(result, code: int, *words: str) -> None:
    assert result.exit_code == code, result.output
    assert "Traceback" not in result.output
    for word in words:
        assert word in result.output, result.output


# --- irmocap ui --actor ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def duet_session(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cli_duet")
    write_duet(folder, 12, FPS, cameras=3)
    return folder


def test_ui_runs_the_studio_with_every_actor(duet_session, tmp_path):
    folder = duet_session
    process = subprocess.Popen([sys.executable, "-c", "from irmocap.cli import main; main()", "ui", str(folder / "rec"),
                                *actor_args(folder), "--port", "0", "--workdir", str(tmp_path)],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                               env={**os.environ, "COLUMNS": "300"})
    try:
        lines, url = [], None
        deadline = time.monotonic() + 60
        while url is None and time.monotonic() < deadline:
            line = process.stdout.readline()
            if not line:
                break
            lines.append(line)
            if "?token=" in line:
                url = line.strip()
        assert url, "".join(lines)
        assert "actors a, b" in "".join(lines)
        request = urllib.request.Request(url.split("?")[0] + "api/state",
                                         headers={TOKEN_HEADER: url.split("token=")[1]})
        with urllib.request.urlopen(request, timeout=30) as response:
            state = json.loads(response.read())
        assert [a["name"] for a in state["actors"]] == ["a", "b"]
        assert sorted(state["configs"]) == ["a", "b"]
        assert state["config_paths"]["b"] == str(folder / "b.mocap")
    finally:
        process.terminate()
        process.wait(timeout=30)


class Finished:
    """A finished `irmocap` process as the checks read it (exit_code, output)."""

    def __init__(self, process: subprocess.CompletedProcess) -> None:
        self.exit_code, self.output = process.returncode, process.stdout


def run_ui(*args) -> Finished:
    """`irmocap ui ...` in its own process, bounded: an input that is not refused would serve forever."""
    command = [sys.executable, "-c", "from irmocap.cli import main; main()", "ui", *map(str, args), "--port", "0"]
    return Finished(subprocess.run(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=60,
                                   env={**os.environ, "COLUMNS": "300"}, stdin=subprocess.DEVNULL))


def test_ui_actor_errors(duet_session):
    folder = duet_session
    rec = folder / "rec"
    missing = run_ui(rec, "--actor", f"a={folder / 'nope.toml'},{folder / 'a.mocap'}")
    one_sentence_error(missing, 1, "--actor a: its models", "nope.toml does not exist")
    no_mocap = run_ui(rec, "--actor", f"a={folder / 'a.toml'},{folder / 'nope.mocap'}")
    one_sentence_error(no_mocap, 1, "--actor a: its .mocap", "does not exist")
    twice = run_ui(rec, "--actor", f"a={folder / 'a.toml'},{folder / 'a.mocap'}",
                   "--actor", f"a={folder / 'b.toml'},{folder / 'b.mocap'}")
    one_sentence_error(twice, 2, "two actors are called 'a'")
    both = run_ui(rec, *actor_args(folder), "--models", folder / "a.toml")
    one_sentence_error(both, 2, "not both")
    malformed = run_ui(rec, "--actor", "a=only.toml")
    one_sentence_error(malformed, 2, "is not NAME=models.toml,actor.mocap")


# --- irmocap label --actor ------------------------------------------------------------------------

@pytest.fixture(scope="module")
def duet_trial(tmp_path_factory):
    """The two synthetic actors' markers as an unlabelled C3D (shuffled columns), their files, the truth."""
    folder = tmp_path_factory.mktemp("label_duet")
    positions, _, truth, a, b = duet_poses(40, FPS)
    order = np.random.default_rng(7).permutation(positions.shape[1])
    irmocap.write_c3d(folder / "duet.c3d", [f"M{i}" for i in range(len(order))], positions[:, order], FPS)
    irmocap.save_models(folder / "a.toml", a.models())
    irmocap.save_models(folder / "b.toml", models_of_b(b))
    a.config().save(folder / "a.mocap")
    b.config().save(folder / "b.mocap")
    return folder, truth


def test_label_names_each_joint_by_its_actor(duet_trial, tmp_path):
    folder, truth = duet_trial
    out = tmp_path / "labelled.c3d"
    result = run("label", folder / "duet.c3d", *actor_args(folder), "--out", out)
    assert result.exit_code == 0, result.output
    for name in ("a", "b"):
        assert f"skeleton {name} fitted" in result.output
    data = irmocap.read_c3d(out)
    labels = list(data["labels"])
    assert labels == [f"{n}:{j}" for n in ("a", "b") for j in irmocap.JOINT_NAMES]
    points = np.asarray(data["positions_mm"])
    knee = irmocap.JOINT_NAMES.index("l_knee")
    for k, name in enumerate(("a", "b")):
        errors = np.linalg.norm(points[5:, 20 * k + knee] - truth[name][5:, knee], axis=1)
        assert np.median(errors) < 5.0, f"{name}'s knee {np.median(errors):.1f} mm from its own"
    bvh = run("label", folder / "duet.c3d", *actor_args(folder), "--out", tmp_path / "duet.bvh")
    assert bvh.exit_code == 0, bvh.output
    assert (tmp_path / "duet_a.bvh").is_file() and (tmp_path / "duet_b.bvh").is_file()
    assert not (tmp_path / "duet.bvh").exists()


def test_label_actor_errors(duet_trial, tmp_path):
    folder, _ = duet_trial
    trial, out = folder / "duet.c3d", tmp_path / "out.c3d"
    missing = run("label", trial, "--actor", f"a={folder / 'nope.toml'},{folder / 'a.mocap'}", "--out", out)
    one_sentence_error(missing, 1, "--actor a: its models", "does not exist")
    twice = run("label", trial, "--actor", f"a={folder / 'a.toml'},{folder / 'a.mocap'}",
                "--actor", f"a={folder / 'b.toml'},{folder / 'b.mocap'}", "--out", out)
    one_sentence_error(twice, 2, "two actors are called 'a'")
    both = run("label", trial, *actor_args(folder), "--models", folder / "a.toml", "--mocap", folder / "a.mocap",
               "--out", out)
    one_sentence_error(both, 2, "not both")
    neither = run("label", trial, "--out", out)
    one_sentence_error(neither, 2, "--models and --mocap", "--actor")
    (tmp_path / "duet_b.bvh").write_text("kept")
    exists = run("label", trial, *actor_args(folder), "--out", tmp_path / "duet.bvh")
    one_sentence_error(exists, 1, "duet_b.bvh exists")
    assert not out.exists() and not (tmp_path / "duet_a.bvh").exists()  # nothing half-written
    assert (tmp_path / "duet_b.bvh").read_text() == "kept"


# --- irmocap teach on a static of two subjects, then label them -----------------------------------

def real(name: str) -> Path:
    path = REAL / name
    if not path.is_file():
        pytest.skip(f"{path} not present")
    return path


def named_markers(path: Path) -> tuple[list[str], np.ndarray]:
    """The physical, labelled markers of a lab file (no model outputs, no '*12' trajectories)."""
    data = irmocap.read_c3d(path)
    keep = [i for i, (kind, label) in enumerate(zip(data["point_kinds"], data["labels"]))
            if kind == "marker" and not label.startswith("*")]
    return [data["labels"][i] for i in keep], np.asarray(data["positions_mm"], dtype=float)[:, keep]


@pytest.fixture(scope="module")
def two_subjects(tmp_path_factory):
    """A static of Anna (PiG FlatFoot-One) and Bo (HC033A, 3 m away) with Vicon's prefixed labels,
    and their two walks in one unlabelled trial."""
    folder = tmp_path_factory.mktemp("two_subjects")
    anna_static, bo_static = real("PiG_Calibration-FlatFoot-One.c3d"), real("HC033A01.c3d")
    labels_a, static_a = named_markers(anna_static)
    labels_b, static_b = named_markers(bo_static)
    bo = read_labelled_trial(bo_static)
    frame_b = static_frame(bo, irmocap.MarkerSet.choose("plug-in-gait", bo.labels).required_labels())
    points = np.concatenate([static_a[:1], static_b[frame_b:frame_b + 1] + BO_SHIFT_MM], axis=1)
    labels = [f"Anna:{label}" for label in labels_a] + [f"Bo:{label}" for label in labels_b]
    irmocap.write_c3d(folder / "static.c3d", labels, points, 100.0)
    _, walk_a = named_markers(real("PiG_Motion-FlatFoot-One.c3d"))
    _, walk_b = named_markers(real("HC033A22.c3d"))
    frames = min(len(walk_a), len(walk_b))
    walks = {"Anna": walk_a[:frames], "Bo": walk_b[:frames] + BO_SHIFT_MM}
    for name, walk in walks.items():
        irmocap.write_c3d(folder / f"{name}.c3d", [f"M{i}" for i in range(walk.shape[1])], walk, 100.0)
    both = np.concatenate([walks["Anna"], walks["Bo"]], axis=1)
    irmocap.write_c3d(folder / "duet.c3d", [f"M{i}" for i in range(both.shape[1])], both, 100.0)
    return folder


def test_teach_a_static_of_two_subjects_writes_one_pair_each(two_subjects, tmp_path):
    folder = two_subjects
    result = run("teach", folder / "static.c3d", "--markerset", "plug-in-gait",
                 "--models", tmp_path / "models.toml", "--mocap", tmp_path / "subject.mocap")
    assert result.exit_code == 0, result.output
    for name in ("Anna", "Bo"):
        assert (tmp_path / f"models_{name}.toml").is_file() and (tmp_path / f"subject_{name}.mocap").is_file()
        assert irmocap.MocapConfig.load(tmp_path / f"subject_{name}.mocap").actor == name
    assert not (tmp_path / "models.toml").exists()
    assert f"--actor Anna={tmp_path / 'models_Anna.toml'},{tmp_path / 'subject_Anna.mocap'}" in result.output
    # Each subject as taught from its own static alone (its own file, no prefixes): the same files.
    for name, own_static in (("Anna", "PiG_Calibration-FlatFoot-One.c3d"), ("Bo", "HC033A01.c3d")):
        alone = run("teach", real(own_static), "--markerset", "plug-in-gait", "--models", tmp_path / f"{name}.toml",
                    "--mocap", tmp_path / f"{name}.mocap", "--actor", name)
        assert alone.exit_code == 0, alone.output
        if name == "Anna":  # her markers are the file's own, bit for bit
            assert (tmp_path / "Anna.toml").read_text() == (tmp_path / "models_Anna.toml").read_text()
            assert (tmp_path / "Anna.mocap").read_text() == (tmp_path / "subject_Anna.mocap").read_text()
            continue
        # Bo's were moved 3 m and stored as float32 again: equal to within its rounding.
        for mine, own in zip(irmocap.load_models(tmp_path / "models_Bo.toml"), irmocap.load_models(tmp_path / "Bo.toml")):
            assert mine.name == own.name and mine.marker_names == own.marker_names
            np.testing.assert_allclose(mine.markers_mm, own.markers_mm, atol=0.01)
        mine, own = (irmocap.MocapConfig.load(tmp_path / f) for f in ("subject_Bo.mocap", "Bo.mocap"))
        for side in ("left", "right"):
            assert getattr(mine, side).elbow_wrist_mm == pytest.approx(getattr(own, side).elbow_wrist_mm, abs=0.01)
            assert getattr(mine, side).knee_ankle_mm == pytest.approx(getattr(own, side).knee_ankle_mm, abs=0.01)


def test_teach_the_chosen_subjects_and_its_errors(two_subjects, tmp_path):
    static = two_subjects / "static.c3d"
    anna = f"Anna={tmp_path / 'anna.toml'},{tmp_path / 'anna.mocap'}"
    chosen = run("teach", static, "--markerset", "plug-in-gait", "--actor", anna)
    assert chosen.exit_code == 0, chosen.output
    assert (tmp_path / "anna.toml").is_file() and (tmp_path / "anna.mocap").is_file()
    assert "not taught: Bo" in chosen.output
    zed = run("teach", static, "--markerset", "plug-in-gait", "--actor", f"Zed={tmp_path / 'z.toml'},{tmp_path / 'z.mocap'}")
    one_sentence_error(zed, 1, "has no subject 'Zed'", "Anna, Bo")
    assert not (tmp_path / "z.toml").exists()
    twice = run("teach", static, "--markerset", "plug-in-gait", "--actor", anna, "--actor", anna)
    one_sentence_error(twice, 2, "two actors are called 'Anna'")
    names = run("teach", static, "--markerset", "plug-in-gait", "--actor", "x", "--actor", "y",
                "--models", tmp_path / "m.toml", "--mocap", tmp_path / "m.mocap")
    one_sentence_error(names, 2, "give the actor's name once")
    mixed = run("teach", static, "--markerset", "plug-in-gait", "--actor", "x", "--actor", anna)
    one_sentence_error(mixed, 2, "not both")
    pose = run("teach", static, "--actor", anna, "--models", tmp_path / "m.toml")
    one_sentence_error(pose, 2, "give --markerset")
    with_models = run("teach", static, "--markerset", "plug-in-gait", "--actor", anna, "--models", tmp_path / "m.toml",
                      "--mocap", tmp_path / "m.mocap")
    one_sentence_error(with_models, 2, "not both")
    # A subject's file exists: nothing is written (not even the other subject's).
    (tmp_path / "models_Bo.toml").write_text("kept")
    exists = run("teach", static, "--markerset", "plug-in-gait", "--models", tmp_path / "models.toml",
                 "--mocap", tmp_path / "subject.mocap")
    one_sentence_error(exists, 1, "models_Bo.toml exists")
    assert not (tmp_path / "models_Anna.toml").exists() and (tmp_path / "models_Bo.toml").read_text() == "kept"


def test_label_two_real_subjects_as_each_alone(two_subjects, tmp_path):
    """What teach wrote labels the two walks in one trial: each actor's joints as its own trial's
    labelling gives them (the same markers), and both fitted."""
    folder = two_subjects
    taught = run("teach", folder / "static.c3d", "--markerset", "plug-in-gait", "--models", tmp_path / "models.toml",
                 "--mocap", tmp_path / "s.mocap")
    assert taught.exit_code == 0, taught.output
    files = {name: (tmp_path / f"models_{name}.toml", tmp_path / f"s_{name}.mocap") for name in ("Anna", "Bo")}
    actors = [arg for name, (m, c) in files.items() for arg in ("--actor", f"{name}={m},{c}")]
    result = run("label", folder / "duet.c3d", *actors, "--out", tmp_path / "duet.c3d")
    assert result.exit_code == 0, result.output
    both = np.asarray(irmocap.read_c3d(tmp_path / "duet.c3d")["positions_mm"])
    for k, (name, (models, mocap)) in enumerate(files.items()):
        alone = run("label", folder / f"{name}.c3d", "--models", models, "--mocap", mocap, "--out", tmp_path / f"{name}.c3d")
        assert alone.exit_code == 0, alone.output
        own = np.asarray(irmocap.read_c3d(tmp_path / f"{name}.c3d")["positions_mm"])
        errors = np.linalg.norm(both[:, 20 * k:20 * k + 20] - own, axis=2)
        # The same skeleton as alone, frame by frame (the other subject's pelvis, 3 m away, fitted
        # Anna's pelvis model better than her own markers in the first frames: her root went 5 m off).
        assert np.isfinite(errors).mean() > 0.9, f"{name}: fitted in too few frames"
        assert np.nanmax(errors) < 1e-3, f"{name}: {np.nanmax(errors):.1f} mm from its own labelling"
        fitted = float(next(line for line in result.output.splitlines() if f"skeleton {name} fitted" in line)
                       .split()[-2])
        assert fitted >= 95.0, result.output


def test_batch_label_with_actors_writes_every_actors_joints(duet_trial, tmp_path):
    pytest.importorskip("distributed")
    folder, truth = duet_trial
    result = run("batch", "label", folder / "duet.c3d", *actor_args(folder), "--format", "bvh", "--out", tmp_path,
                 "--workers", 1)
    assert result.exit_code == 0, result.output
    assert (tmp_path / "duet_a.bvh").is_file() and (tmp_path / "duet_b.bvh").is_file()
    assert "skeleton b fitted" in (tmp_path / "duet.label.txt").read_text()
    refused = run("batch", "label", folder / "duet.c3d", *actor_args(folder), "--models", folder / "a.toml",
                  "--format", "bvh", "--out", tmp_path / "again")
    one_sentence_error(refused, 2, "not both")
