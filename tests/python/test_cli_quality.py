"""Issue 17's honest outputs: `export`, `label`, `replay` and `serve` report how often the models were
found and the skeleton fitted and complete, warn when another actor's models are used (and exit 3
with --min-complete), check their outputs before any work, and end a Ctrl-C with one line saying
what was kept (exit code 130), files complete with the frames done or not written at all."""

from __future__ import annotations

import importlib
import re
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import irmocap
from irmocap.cli import main
from irmocap.cli.common import frames_text
from irmocap.cli.label import FitChunks
from irmocap.cli.quality import EXIT_BELOW_MIN_COMPLETE, MODEL_FOUND_WARN_PCT, SKELETON_COMPLETE_WARN_PCT
from test_mocap_session import FRAMES, actor_session  # noqa: F401  (the rendered actor fixture)

ezc3d = pytest.importorskip("ezc3d")


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args], prog_name="irmocap", catch_exceptions=False)


def cli_module(name: str):
    # irmocap.cli.<name> as an attribute is the click command; the module is in sys.modules.
    return importlib.import_module(f"irmocap.cli.{name}")


def actor_args(folder: Path) -> list:
    return ["--models", folder / "models.toml", "--mocap", folder / "actor.mocap"]


def write_other_actor(folder: Path) -> list:
    """Another actor's files: a vest 5 % larger and limbs 15 % longer than the walking actor's."""
    actor = irmocap.SyntheticActor()
    models = [irmocap.RigidModel(m.name, m.markers_mm * (1.05 if m.name == "vest" else 1.0), m.tolerance_mm,
                                 m.position_marker, m.marker_names) for m in actor.models()]
    config = actor.config()
    for side in ("left", "right"):
        for segment in ("shoulder_elbow", "elbow_wrist", "hip_knee", "knee_ankle", "ankle_foot"):
            name = f"distances_mm.{side}.{segment}"
            config.set(name, config.get(name) * 1.15)
    folder.mkdir(parents=True, exist_ok=True)
    irmocap.save_models(folder / "models.toml", models)
    config.save(folder / "actor.mocap")
    return actor_args(folder)


@pytest.fixture(scope="module")
def other_actor(tmp_path_factory) -> list:
    return write_other_actor(tmp_path_factory.mktemp("other_actor"))


@pytest.fixture(scope="module")
def unlabeled_trial(tmp_path_factory) -> tuple[Path, list]:
    """40 frames of the walking actor's markers in a shuffled order (a C3D without labels), and the actor."""
    folder = tmp_path_factory.mktemp("trial")
    actor = irmocap.SyntheticActor()
    poses = [actor.pose("walking", f / 100.0) for f in range(40)]
    order = np.random.default_rng(5).permutation(len(poses[0]["labels"]))
    points = np.stack([p["markers_mm"][order] for p in poses])
    irmocap.write_c3d(folder / "unlabeled.c3d", [f"U{i}" for i in range(points.shape[1])], points, 100.0)
    irmocap.save_models(folder / "models.toml", actor.models())
    actor.config().save(folder / "actor.mocap")
    return folder / "unlabeled.c3d", actor_args(folder)


def bvh_motion(path: Path) -> list[str]:
    lines = path.read_text().splitlines()
    return lines[lines.index(next(line for line in lines if line.startswith("Frame Time:"))) + 1:]


def warnings(output: str) -> list[str]:
    return [line for line in output.splitlines() if line.startswith("warning:")]


def percent(output: str, row: str) -> float:
    return float(re.search(rf"{re.escape(row)}\s+│\s+([\d.]+) %", output).group(1))


# --- quality gates -----------------------------------------------------------------------------

def test_export_with_another_actors_models_warns_and_says_what_the_bvh_holds(actor_session, other_actor,
                                                                             tmp_path):  # noqa: F811
    folder, _, _ = actor_session
    out = tmp_path / "walk.bvh"
    result = run("export", folder / "rec", *other_actor, "--out", out, "--out", tmp_path / "walk.trc")
    assert result.exit_code == 0, result.output
    text = " ".join(result.output.split())  # the console wraps long lines
    complete, fitted = percent(result.output, "skeleton complete (all 20 joints)"), percent(result.output,
                                                                                             "skeleton fitted")
    assert complete < SKELETON_COMPLETE_WARN_PCT and percent(result.output, "model vest found") < MODEL_FOUND_WARN_PCT
    assert f"warning: skeleton complete in only {complete:.1f} % of frames (fitted in {fitted:.1f} %): are --models " \
           "and --mocap this actor's? Teach them from this actor's T-pose" in text
    assert "warning: model vest found in only" in text
    # The frames without a fit: how many, and what the BVH holds for them (the last fitted pose, repeated).
    unfitted = int(re.search(rf"no skeleton fit in (\d+) of {FRAMES} frames", text).group(1))
    assert unfitted == round(FRAMES * (1.0 - fitted / 100.0))
    poses = int(re.search(rf"walk.bvh holds (\d+) distinct poses in {FRAMES} frames", text).group(1))
    motion = bvh_motion(out)
    assert len(motion) == FRAMES
    assert poses == 1 + sum(a != b for a, b in zip(motion, motion[1:])) and poses < FRAMES / 2
    assert "the outputs repeat the last fitted skeleton" in text

    gated = run("export", folder / "rec", *other_actor, "--out", out, "--overwrite", "--min-complete", 50)
    assert gated.exit_code == EXIT_BELOW_MIN_COMPLETE == 3, gated.output
    gated_text = " ".join(gated.output.split())
    assert f"below --min-complete 50: exit code 3 (the files are written and kept: {out})" in gated_text
    assert len(bvh_motion(out)) == FRAMES  # written and kept


def test_export_with_the_actors_own_models_does_not_warn(actor_session, tmp_path):  # noqa: F811
    folder, _, _ = actor_session
    result = run("export", folder / "rec", *actor_args(folder), "--out", tmp_path / "walk.bvh", "--min-complete", 90)
    assert result.exit_code == 0, result.output
    assert percent(result.output, "skeleton complete (all 20 joints)") >= SKELETON_COMPLETE_WARN_PCT
    assert percent(result.output, "model vest found") == 100.0
    assert not warnings(result.output) and "no skeleton fit" not in result.output and "exit code" not in result.output


def test_label_with_another_actor_warns_and_exits_3_with_min_complete(unlabeled_trial, other_actor, tmp_path):
    trial, own = unlabeled_trial
    out = tmp_path / "labelled.trc"
    result = run("label", trial, *other_actor, "--out", out)
    assert result.exit_code == 0, result.output
    assert percent(result.output, "skeleton complete (all 20 joints)") < SKELETON_COMPLETE_WARN_PCT
    assert any("skeleton complete in only" in line for line in warnings(result.output)), result.output
    gated = run("label", trial, *other_actor, "--out", out, "--overwrite", "--min-complete", 90)
    assert gated.exit_code == 3, gated.output
    assert f"{out} is written and kept" in " ".join(gated.output.split())
    assert irmocap.read_trc(out)["positions_mm"].shape == (40, 20, 3)
    # The BVH of another actor's fit: what it holds in the frames without a fit.
    bvh = run("label", trial, *other_actor, "--out", tmp_path / "labelled.bvh")
    poses = int(re.search(r"labelled.bvh holds (\d+) distinct poses in 40 frames", " ".join(bvh.output.split()))[1])
    motion = bvh_motion(tmp_path / "labelled.bvh")
    assert poses == 1 + sum(a != b for a, b in zip(motion, motion[1:]))

    matched = run("label", trial, *own, "--out", tmp_path / "own.trc", "--min-complete", 90)
    assert matched.exit_code == 0, matched.output
    assert percent(matched.output, "skeleton complete (all 20 joints)") == 100.0
    assert not warnings(matched.output) and "no skeleton fit" not in matched.output


def test_replay_and_serve_warn_and_gate_too(actor_session, other_actor):  # noqa: F811
    folder, _, _ = actor_session
    replay = run("replay", folder / "rec", *other_actor, "--min-complete", 50)
    assert replay.exit_code == 3 and any("skeleton complete in only" in w for w in warnings(replay.output))
    assert "nothing is written without --rerun" in " ".join(replay.output.split())
    own = run("replay", folder / "rec", *actor_args(folder), "--min-complete", 90)
    assert own.exit_code == 0 and not warnings(own.output), own.output
    serve = run("serve", folder / "rec", *other_actor, "--vmc", "127.0.0.1:39999", "--speed", 20, "--min-complete", 50)
    assert serve.exit_code == 3, serve.output
    assert "skeleton fitted" in serve.output and any("model vest found in only" in w for w in warnings(serve.output))
    # --min-complete needs a skeleton to gate.
    assert run("replay", folder / "rec", "--min-complete", 50).exit_code == 2
    assert run("export", folder / "rec", "--models", folder / "models.toml", "--out", "x.c3d",
               "--min-complete", 50).exit_code == 2
    assert run("replay", folder / "rec", *actor_args(folder), "--min-complete", 101).exit_code == 2


# --- outputs checked before any work ------------------------------------------------------------

def test_outputs_are_checked_before_the_session_is_opened(actor_session, unlabeled_trial, tmp_path,
                                                          monkeypatch):  # noqa: F811
    folder, _, _ = actor_session
    trial, own = unlabeled_trial

    def no_work(*args, **kwargs):
        raise AssertionError("the session was opened before the outputs were checked")

    for name in ("export", "replay"):
        monkeypatch.setattr(cli_module(name), "open_session", no_work)
    monkeypatch.setitem(cli_module("label").READERS, ".c3d", no_work)
    (tmp_path / "taken.bvh").write_text("keep me")
    (tmp_path / "folder.bvh").mkdir()
    cases = [
        (["export", folder / "rec", *actor_args(folder), "--out", tmp_path / "walk.c3d", "--out",
          tmp_path / "nodir" / "x.bvh"], f"--out {tmp_path / 'nodir' / 'x.bvh'}: the folder {tmp_path / 'nodir'} "
                                         "does not exist: create the folder first"),
        (["export", folder / "rec", *actor_args(folder), "--out", tmp_path / "taken.bvh"],
         f"{tmp_path / 'taken.bvh'} exists: choose another --out or pass --overwrite"),
        (["export", folder / "rec", *actor_args(folder), "--out", tmp_path / "folder.bvh", "--overwrite"],
         f"--out {tmp_path / 'folder.bvh'} is a folder"),
        (["label", trial, *own, "--out", tmp_path / "nodir" / "x.trc"], "does not exist: create the folder first"),
        (["replay", folder / "rec", "--rerun", tmp_path / "nodir" / "x.rrd"],
         f"--rerun {tmp_path / 'nodir' / 'x.rrd'}: the folder"),
    ]
    for args, message in cases:
        result = run(*args)
        assert result.exit_code == 1, (args, result.output)
        assert message in " ".join(result.output.split()), result.output
        assert "Traceback" not in result.output
    assert (tmp_path / "taken.bvh").read_text() == "keep me" and not (tmp_path / "walk.c3d").exists()
    same = run("export", folder / "rec", *actor_args(folder), "--out", tmp_path / "a.bvh", "--out", tmp_path / "a.bvh")
    assert same.exit_code == 2 and "the same file is given twice" in same.output


def test_calibrate_and_mask_check_their_output_before_reading_the_session(actor_session, tmp_path,
                                                                         monkeypatch):  # noqa: F811
    folder, _, _ = actor_session
    rig = tmp_path / "rig.toml"
    irmocap.Rig.load(folder / "rec" / "rig.toml").save(rig)

    def no_work(*args, **kwargs):
        raise AssertionError("the session was read before the output was checked")

    for attribute in ("read_wand_session", "detect_session_blobs", "learn_session_mask"):
        monkeypatch.setattr(irmocap._core, attribute, no_work)
    nodir = tmp_path / "nodir" / "rig.toml"
    cases = [
        ["calibrate", "wand", folder / "rec", "--wand-mm", 500, "--out", nodir],
        ["calibrate", "floor", folder / "rec", "--rig", rig, "--out", nodir],
        ["mask", folder / "rec", "--rig", rig, "--out", nodir],
    ]
    for args in cases:
        result = run(*args)
        assert result.exit_code == 1, (args, result.output)
        assert f"the folder {nodir.parent} does not exist" in " ".join(result.output.split()), result.output
    assert not nodir.parent.exists()


# --- Ctrl-C -------------------------------------------------------------------------------------

class SigintAfter:
    """A session that sends this process SIGINT (what Ctrl-C does) after delivering `frames` frames."""

    def __init__(self, session, frames: int) -> None:
        self.session = session
        self.frames = frames

    def __enter__(self):
        self.session.__enter__()
        return self

    def __exit__(self, *exc):
        return self.session.__exit__(*exc)

    def __getattr__(self, name):
        return getattr(self.session, name)

    def __iter__(self):
        for index, fc in enumerate(self.session):
            if index == self.frames:
                signal.raise_signal(signal.SIGINT)
            yield fc


def interrupt_sessions(monkeypatch, module: str, frames: int) -> None:
    module = cli_module(module)
    real = module.open_session
    monkeypatch.setattr(module, "open_session", lambda *a, **k: SigintAfter(real(*a, **k), frames))


def last_line(output: str) -> str:
    return output.strip().splitlines()[-1]


def test_ctrl_c_in_export_writes_every_file_with_the_frames_done(actor_session, tmp_path, monkeypatch):  # noqa: F811
    folder, _, _ = actor_session
    interrupt_sessions(monkeypatch, "export", 10)
    outs = [tmp_path / f"walk.{ext}" for ext in ("bvh", "c3d", "trc", "csm", "raw")]
    result = run("export", folder / "rec", *actor_args(folder), *[a for out in outs for a in ("--out", out)])
    assert result.exit_code == 130, result.output
    line = last_line(result.output)
    assert line.startswith(f"interrupted after 10 of {FRAMES} frames: walk.bvh written with 10 frames, "), line
    written = {name: int(n) for name, n in re.findall(r"(walk\.\w+) written with (\d+) frames", line)}
    assert sorted(written) == sorted(out.name for out in outs)
    # Each file is complete with the frames its line says (the pipeline may run a few frames ahead
    # of the loop that collects the BVH), and nothing half-written is left.
    assert f"Frames: {written['walk.bvh']}" in outs[0].read_text() and len(bvh_motion(outs[0])) == 10
    assert ezc3d.c3d(str(outs[1]))["data"]["points"].shape[2] == written["walk.c3d"]
    assert irmocap.read_trc(outs[2])["positions_mm"].shape[0] == written["walk.trc"]
    assert irmocap.read_csm(outs[3])["positions_mm"].shape[0] == written["walk.csm"]
    assert irmocap.read_raw(outs[4]).shape[0] == written["walk.raw"]
    assert all(10 <= n < FRAMES for n in written.values()), written
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(out.name for out in outs)
    assert "Aborted" not in result.output


def test_ctrl_c_before_the_first_frame_writes_no_bvh(actor_session, tmp_path, monkeypatch):  # noqa: F811
    folder, _, _ = actor_session
    interrupt_sessions(monkeypatch, "export", 0)
    result = run("export", folder / "rec", *actor_args(folder), "--out", tmp_path / "walk.bvh")
    assert result.exit_code == 130, result.output
    assert last_line(result.output) == f"interrupted after 0 of {FRAMES} frames: no file written"
    assert not any(tmp_path.iterdir())


def test_ctrl_c_in_replay_keeps_the_rerun_recording_of_the_frames_done(actor_session, tmp_path,
                                                                      monkeypatch):  # noqa: F811
    pytest.importorskip("rerun")
    folder, _, _ = actor_session
    interrupt_sessions(monkeypatch, "replay", 7)
    out = tmp_path / "walk.rrd"
    result = run("replay", folder / "rec", *actor_args(folder), "--rerun", out)
    assert result.exit_code == 130, result.output
    assert last_line(result.output) == f"interrupted after 7 of {FRAMES} frames: {out} written with 7 frames"
    assert out.stat().st_size > 0 and not Path(f"{out}.partial").exists()
    assert re.search(r"^\s*frames\s+│\s+7\s*$", result.output, re.MULTILINE)  # the summary of what was replayed


def test_ctrl_c_in_serve_stops_with_its_summary(actor_session, monkeypatch):  # noqa: F811
    folder, _, _ = actor_session
    interrupt_sessions(monkeypatch, "serve", 5)
    result = run("serve", folder / "rec", *actor_args(folder), "--vmc", "127.0.0.1:39999", "--speed", 20, "--loop")
    assert result.exit_code == 130, result.output
    assert "served 5 frames" in result.output and "skeleton complete" in result.output
    assert last_line(result.output) == "interrupted after streaming 5 frames (serve writes no file)"


def test_ctrl_c_in_label_writes_the_frames_fitted(unlabeled_trial, tmp_path, monkeypatch):
    trial, own = unlabeled_trial

    class InterruptedFitter(irmocap.SkeletonFitter):
        calls = 0

        def fit_trial(self, frames_mm):
            InterruptedFitter.calls += 1
            if InterruptedFitter.calls == 4:
                signal.raise_signal(signal.SIGINT)
            return super().fit_trial(frames_mm)

    monkeypatch.setattr(cli_module("label")._core, "SkeletonFitter", InterruptedFitter)
    out = tmp_path / "labelled.trc"
    result = run("label", trial, *own, "--out", out)
    assert result.exit_code == 130, result.output
    done = irmocap.read_trc(out)["positions_mm"].shape[0]
    assert 3 <= done < 40  # three calls of at least one frame each
    assert last_line(result.output) == f"interrupted after {done} of 40 frames: {out} written with {frames_text(done)}"


def test_ctrl_c_in_record_keeps_a_complete_session(actor_session, tmp_path, monkeypatch):  # noqa: F811
    folder, _, _ = actor_session
    real = irmocap._core.Session
    monkeypatch.setattr(irmocap._core, "Session", lambda **options: SigintAfter(real(**options), 12))
    out = tmp_path / "copy"
    result = run("record", "--source", f"replay:{folder / 'rec'}", "--out", out)
    assert result.exit_code == 130, result.output
    monkeypatch.undo()
    written = irmocap.Session(source=f"replay:{out}").frame_count
    assert 12 <= written < FRAMES
    assert last_line(result.output) == (f"interrupted after {written} of {FRAMES} frames: {out} kept as a complete "
                                        f"session of {written} frames")


@pytest.fixture(scope="module")
def wand_session(tmp_path_factory) -> Path:
    rig = irmocap.ring_rig(3)
    _, wand = irmocap.simulate_wand_session(rig, volume_half_size_mm=(900.0, 900.0, 600.0), num_frames=30, seed=8)
    folder = tmp_path_factory.mktemp("wand") / "wand"
    irmocap.render_session(folder, rig, wand, 100.0)
    return folder


class SigintAtProgress:
    """common.progress_callback whose callback sends SIGINT when `after` frames are done."""

    def __init__(self, real, after: int) -> None:
        self.real = real
        self.after = after

    def __call__(self, progress, task):
        update = self.real(progress, task)

        def interrupting(done: int, total: int) -> None:
            update(done, total)
            interrupting.done = update.done
            if done == self.after:
                signal.raise_signal(signal.SIGINT)

        interrupting.done = 0
        return interrupting


def test_ctrl_c_in_calibrate_and_mask_writes_nothing(wand_session, tmp_path, monkeypatch):
    for name in ("calibrate", "mask"):
        module = cli_module(name)
        monkeypatch.setattr(module, "progress_callback", SigintAtProgress(module.progress_callback, 5))
    rig = tmp_path / "rig.toml"
    wand = run("calibrate", "wand", wand_session, "--wand-mm", 500, "--out", rig)
    assert wand.exit_code == 130, wand.output
    assert last_line(wand.output) == f"interrupted while detecting the wand, after 5 frames: {rig} not written"
    masked = run("mask", wand_session, "--out", rig)
    assert masked.exit_code == 130, masked.output
    assert last_line(masked.output) == f"interrupted after reading 5 frames of the empty volume: {rig} not written"
    assert not any(tmp_path.iterdir())


def test_ctrl_c_anywhere_else_is_one_line_not_aborted(actor_session, monkeypatch):  # noqa: F811
    folder, _, _ = actor_session
    interrupt_sessions(monkeypatch, "teach", 0)
    result = run("teach", folder / "rec", "--list")
    assert result.exit_code == 130, result.output
    assert last_line(result.output) == "interrupted before the end: no file was left half-written"


# --- label's chunks -----------------------------------------------------------------------------

@pytest.mark.parametrize("frames_per_s", [12.0, 400.0, 50000.0])
def test_label_fits_in_chunks_of_about_a_tenth_of_a_second(frames_per_s):
    """Whatever a trial costs per frame, no fit_trial call lasts more than 0.2 s (the bar moves, Ctrl-C
    is answered), and a fast trial still takes few calls."""
    chunks, done, calls, longest_s = FitChunks(), 0, 0, 0.0
    total = 3000
    while done < total:
        frames = min(chunks.size, total - done)
        seconds = frames / frames_per_s
        chunks.took(frames, seconds)
        done, calls, longest_s = done + frames, calls + 1, max(longest_s, seconds)
    assert longest_s <= 0.2
    assert calls <= max(20, 1.5 * total / (frames_per_s * chunks.target_s))


def slow_trial(folder: Path) -> tuple[Path, list]:
    """Another actor among 100 stray markers: 20 frames/s or slower, as a wrong actor on a
    Plug-in-Gait trial with its model outputs."""
    actor = irmocap.SyntheticActor()
    points = np.stack([actor.pose("walking", f / 100.0)["markers_mm"] for f in range(300)])
    rng = np.random.default_rng(1)
    stray = np.nanmean(points, axis=(0, 1)) + rng.normal(0.0, 300.0, size=(len(points), 100, 3))
    points = np.concatenate([points, stray], axis=1)
    irmocap.write_c3d(folder / "crowded.c3d", [f"U{i}" for i in range(points.shape[1])], points, 100.0)
    return folder / "crowded.c3d", write_other_actor(folder / "other")


def test_ctrl_c_stops_label_of_a_slow_trial_at_once(tmp_path):
    trial, other = slow_trial(tmp_path)
    out = tmp_path / "crowded.trc"
    # The child says when it starts fitting; Ctrl-C (SIGINT) comes half a second later.
    child = ("import sys; import irmocap; from irmocap.cli import main\n"
             "class Announcing(irmocap.SkeletonFitter):\n"
             "    def fit_trial(self, frames):\n"
             "        if not getattr(self, 'announced', False):\n"
             "            self.announced = True; print('fitting', file=sys.stderr, flush=True)\n"
             "        return super().fit_trial(frames)\n"
             "irmocap._core.SkeletonFitter = Announcing\n"
             "main(sys.argv[1:], prog_name='irmocap')\n")
    # The installed package (the source tree's python/ has no built extension).
    process = subprocess.Popen([sys.executable, "-c", child, "label", str(trial), *map(str, other), "--out", str(out)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        ready, _, _ = select.select([process.stderr], [], [], 60.0)
        assert ready and process.stderr.readline().strip() == "fitting"
        time.sleep(0.5)
        sent = time.perf_counter()
        process.send_signal(signal.SIGINT)
        stdout, stderr = process.communicate(timeout=30)
        latency_s = time.perf_counter() - sent
    finally:
        process.kill()
    assert process.returncode == 130, stdout + stderr
    assert latency_s < 2.0, latency_s
    done = irmocap.read_trc(out)["positions_mm"].shape[0]
    assert 0 < done < 300
    assert last_line(stdout) == f"interrupted after {done} of 300 frames: {out} written with {frames_text(done)}"
