"""`irmocap batch replay|label|export` and `irmocap.batch` on Dask distributed (issue 18, item 4):
each take's files are byte for byte those of the single command run on it alone, a broken take is
listed with its error while the others finish (exit code 1), a running scheduler is used with
--scheduler, and nothing is half-written."""

from __future__ import annotations

import re
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import irmocap
from irmocap import simulate
from irmocap.cli import main

distributed = pytest.importorskip("distributed")

REAL = Path(__file__).resolve().parents[3] / "shared/data/real"
FPS = 60.0


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args], prog_name="irmocap", catch_exceptions=False)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def scheduler():
    """A running Dask scheduler on a free loopback port and two single-threaded worker processes,
    started as a cluster's hosts start them (`dask scheduler`, `dask worker ADDRESS`)."""
    address = f"tcp://127.0.0.1:{free_port()}"
    dask_cli = [sys.executable, "-m", "dask"]
    started = [subprocess.Popen([*dask_cli, "scheduler", "--host", "127.0.0.1", "--port", address.rsplit(":", 1)[1],
                                 "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        started.append(subprocess.Popen([*dask_cli, "worker", address, "--nworkers", "2", "--nthreads", "1",
                                         "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        with distributed.Client(address, timeout="60s") as client:
            client.wait_for_workers(2, timeout=60)
        yield address
    finally:
        for process in reversed(started):
            process.terminate()
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()


def write_trials(folder: Path, count: int) -> list[Path]:
    """`count` unlabeled C3D trials of the synthetic actor walking (each a different stretch and
    marker order), with its models.toml and actor.mocap in `folder`."""
    folder.mkdir(parents=True, exist_ok=True)
    actor = irmocap.SyntheticActor()
    trials = []
    for k in range(count):
        poses = [actor.pose("walking", (f + 9 * k) / 100.0) for f in range(30 + 4 * k)]
        order = np.random.default_rng(k).permutation(len(poses[0]["labels"]))
        points = np.stack([p["markers_mm"][order] for p in poses])
        trials.append(folder / f"walk{k}.c3d")
        irmocap.write_c3d(trials[-1], [f"U{i}" for i in range(points.shape[1])], points, 100.0)
    irmocap.save_models(folder / "models.toml", actor.models())
    actor.config().save(folder / "actor.mocap")
    return trials


@pytest.fixture(scope="module")
def trials(tmp_path_factory) -> list[Path]:
    return write_trials(tmp_path_factory.mktemp("trials"), 8)


@pytest.fixture(scope="module")
def sessions(tmp_path_factory) -> list[Path]:
    """Three short sessions of the synthetic actor seen by the thesis' two cameras, with the actor's files beside."""
    folder = tmp_path_factory.mktemp("sessions")
    actor = irmocap.SyntheticActor()
    takes = []
    for k, frames in enumerate((14, 18, 22)):
        poses = [actor.pose("walking", (f + 11 * k) / FPS) for f in range(frames)]
        takes.append(folder / f"take{k}")
        irmocap.render_session(takes[-1], simulate.thesis_rig(2), np.stack([p["markers_mm"] for p in poses]), FPS,
                               marker_names=poses[0]["labels"])
    irmocap.save_models(folder / "models.toml", actor.models())
    actor.config().save(folder / "actor.mocap")
    return takes


def actor_files(take: Path) -> list[Path | str]:
    return ["--models", take.parent / "models.toml", "--mocap", take.parent / "actor.mocap"]


def without_timing(report: str) -> str:
    """A replay report without its rows of measured speed (frames/s, pipeline ms), which differ run to run."""
    return "\n".join(line for line in report.splitlines() if not re.match(r"\s*(frames/s|pipeline ms)", line))


def test_batch_label_of_8_trials_on_2_workers_writes_the_files_of_8_single_runs_and_lists_a_broken_one(
        trials, tmp_path):
    broken = trials[0].parent / "broken.c3d"
    broken.write_bytes(b"not a c3d file at all" * 10)
    takes = [*trials[:4], broken, *trials[4:]]
    out = tmp_path / "labelled"
    result = run("batch", "label", *takes, *actor_files(trials[0]), "--format", "trc", "--out", out, "--workers", 2)
    assert result.exit_code == 1, result.output
    # The broken trial is listed with its error; the eight others finished.
    assert re.search(r"broken .*failed \(1\)", result.output), result.output
    assert "1 of 9 takes failed: broken: " in result.output and "broken.c3d" in result.output
    assert "9/9" in result.output  # the progress bar went over every take
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [f"{t.stem}.trc" for t in trials] + [f"{t.stem}.label.txt" for t in trials])
    for trial in trials:
        alone = tmp_path / "alone" / trial.stem
        alone.mkdir(parents=True)
        single = run("label", trial, *actor_files(trial), "--out", alone / f"{trial.stem}.trc")
        assert single.exit_code == 0, single.output
        assert (out / f"{trial.stem}.trc").read_bytes() == (alone / f"{trial.stem}.trc").read_bytes()
        assert (out / f"{trial.stem}.label.txt").read_text() == single.stdout


def test_batch_export_and_replay_on_a_running_scheduler_equal_single_runs(sessions, scheduler, tmp_path):
    out = tmp_path / "exported"
    result = run("batch", "export", *sessions, *actor_files(sessions[0]), "--format", "bvh", "--format", "c3d",
                 "--out", out, "--scheduler", scheduler)
    assert result.exit_code == 0, result.output
    reports = tmp_path / "reports"
    replayed = run("batch", "replay", *sessions, *actor_files(sessions[0]), "--out", reports, "--scheduler", scheduler)
    assert replayed.exit_code == 0, replayed.output
    assert "3/3" in replayed.output and "100.0 %" in replayed.output  # progress over takes; the skeleton column
    for take in sessions:
        alone = tmp_path / "alone" / take.name
        alone.mkdir(parents=True)
        single = run("export", take, *actor_files(take), "--out", alone / f"{take.name}.bvh",
                     "--out", alone / f"{take.name}.c3d")
        assert single.exit_code == 0, single.output
        for kind in (".bvh", ".c3d"):
            assert (out / f"{take.name}{kind}").read_bytes() == (alone / f"{take.name}{kind}").read_bytes(), kind
        single_replay = run("replay", take, *actor_files(take))
        assert single_replay.exit_code == 0, single_replay.output
        report = (reports / f"{take.name}.replay.txt").read_text()
        frames = len(list((take / "cam0").iterdir()))
        assert re.search(rf"^\s*frames\s+│\s+{frames}\b", report, re.MULTILINE), report
        assert without_timing(report) == without_timing(single_replay.stdout)


def test_the_python_api_returns_every_take_in_order_and_refuses_before_any_work(trials, scheduler, tmp_path):
    out = tmp_path / "api"
    ended = []
    missing = trials[0].parent / "missing.c3d"
    results = irmocap.batch("label", [trials[2], missing, trials[1]], out, models=trials[0].parent / "models.toml",
                            mocap=trials[0].parent / "actor.mocap", formats=[".bvh"], scheduler=scheduler,
                            on_result=ended.append)
    assert [r.name for r in results] == ["walk2", "missing", "walk1"]
    assert sorted(r.name for r in ended) == ["missing", "walk1", "walk2"]
    assert [r.ok for r in results] == [True, False, True]
    assert results[1].exit_code == 1 and "missing.c3d does not exist" in results[1].error and not results[1].outputs
    assert results[0].outputs == [out / "walk2.bvh", out / "walk2.label.txt"]
    assert results[0].skeleton_complete == "100.0 %" and results[0].error is None
    assert (out / "walk2.bvh").read_text().startswith("HIERARCHY")
    # Outputs that exist stop the batch before any work (FileExistsError); --overwrite replaces them.
    stamp = (out / "walk2.bvh").stat().st_mtime_ns
    with pytest.raises(FileExistsError, match="walk2.bvh"):
        irmocap.batch("label", [trials[2]], out, models=trials[0].parent / "models.toml",
                      mocap=trials[0].parent / "actor.mocap", formats=["bvh"], scheduler=scheduler)
    assert (out / "walk2.bvh").stat().st_mtime_ns == stamp
    again = irmocap.batch("label", [trials[2]], out, models=trials[0].parent / "models.toml",
                          mocap=trials[0].parent / "actor.mocap", formats=["bvh"], scheduler=scheduler, overwrite=True)
    assert again[0].ok and (out / "walk2.bvh").read_bytes() == results[0].outputs[0].read_bytes()
    # No temporary file is left beside the outputs.
    assert sorted(p.name for p in out.iterdir()) == ["walk1.bvh", "walk1.label.txt", "walk2.bvh", "walk2.label.txt"]


def test_takes_below_min_complete_keep_their_outputs_and_give_exit_code_3(trials, scheduler, tmp_path):
    actor = irmocap.SyntheticActor()
    poses = [actor.pose("walking", f / 100.0) for f in range(20)]
    keep = [i for i, name in enumerate(poses[0]["labels"]) if name != "l_wrist"]  # the wrist is never seen
    no_wrist = tmp_path / "no_wrist.c3d"
    irmocap.write_c3d(no_wrist, [f"U{i}" for i in keep], np.stack([p["markers_mm"][keep] for p in poses]), 100.0)
    out = tmp_path / "gated"
    result = run("batch", "label", trials[0], no_wrist, *actor_files(trials[0]), "--min-complete", 50, "--out", out,
                 "--scheduler", scheduler)
    assert result.exit_code == 3, result.output
    assert re.search(r"no_wrist .*below gate \(3\)", result.output), result.output
    assert "1 of 2 takes are below --min-complete (their outputs are kept): no_wrist" in result.output
    assert (out / "no_wrist.bvh").is_file() and (out / "walk0.bvh").is_file()


def test_every_batch_command_explains_itself_with_an_example():
    for command in ("label", "export", "replay"):
        result = run("batch", command, "--help")
        assert result.exit_code == 0 and f"irmocap batch {command} " in result.output, result.output
    assert "irmocap batch label" in run("batch", "--help").output
    assert "batch " in run("--help").output


def test_without_dask_batch_says_what_to_install(trials, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed fails as when it is not installed
    result = run("batch", "label", trials[0], *actor_files(trials[0]), "--out", tmp_path / "o")
    assert result.exit_code == 1 and "needs Dask distributed: pip install 'irmocap[batch]'" in result.output
    assert not (tmp_path / "o").exists()


def test_bad_batches_say_what_to_do(trials, tmp_path):
    models = actor_files(trials[0])
    twin = tmp_path / "other" / trials[0].name
    twin.parent.mkdir()
    twin.write_bytes(trials[0].read_bytes())
    same_name = run("batch", "label", trials[0], twin, *models, "--out", tmp_path / "o")
    assert same_name.exit_code == 2 and "two takes would write outputs of one name, walk0" in same_name.output
    assert run("batch", "label", *models, "--out", tmp_path / "o").exit_code == 2  # no takes
    assert run("batch", "label", trials[0], *models, "--format", "png", "--out", tmp_path / "o").exit_code == 2
    assert run("batch", "export", trials[0], *models, "--out", tmp_path / "o").exit_code == 2  # no --format
    bvh_without_actor = run("batch", "export", trials[0], "--format", "bvh", "--out", tmp_path / "o")
    assert bvh_without_actor.exit_code == 2 and "give --models and --mocap" in bvh_without_actor.output
    a_file = tmp_path / "file"
    a_file.write_text("x")
    assert run("batch", "label", trials[0], *models, "--out", a_file).exit_code == 2
    both = run("batch", "label", trials[0], *models, "--out", tmp_path / "o", "--workers", 2,
               "--scheduler", "tcp://x:1")
    assert both.exit_code == 2 and "--workers sizes the local cluster" in both.output
    assert not (tmp_path / "o").exists()
    # A scheduler that is not there: one line, exit code 1.
    port = free_port()
    import dask

    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        nobody = run("batch", "label", trials[0], *models, "--out", tmp_path / "n",
                     "--scheduler", f"tcp://127.0.0.1:{port}")
    assert nobody.exit_code == 1, nobody.output
    assert f"no Dask scheduler answers at tcp://127.0.0.1:{port}" in nobody.output, nobody.output


def test_batch_label_of_real_trials_equals_single_runs(scheduler, tmp_path):
    """Three real Vicon Plug-in-Gait trials of one subject, its models taught from its static trial."""
    from irmocap import plug_in_gait
    from irmocap.labelled_trial import read_labelled_trial

    names = ["PiG_Motion-FlatFoot-One", "PiG_Motion-FlatFoot-Hole", "PiG_Calibration-FlatFoot-Hole"]
    static_path = REAL / "PiG_Calibration-FlatFoot-One.c3d"
    if not all((REAL / f"{n}.c3d").is_file() for n in names) or not static_path.is_file():
        pytest.skip(f"{REAL} has no Plug-in-Gait trials")
    static = read_labelled_trial(static_path)
    columns = [static.labels.index(m) for m in plug_in_gait.MARKERS]
    models_list, config = plug_in_gait.teach_from_static(plug_in_gait.MARKERS, static.positions_mm[0][columns])
    models, mocap = tmp_path / "models.toml", tmp_path / "subject.mocap"
    irmocap.save_models(models, models_list)
    config.save(mocap)
    out = tmp_path / "labelled"
    result = run("batch", "label", *[REAL / f"{n}.c3d" for n in names], "--models", models, "--mocap", mocap,
                 "--out", out, "--scheduler", scheduler)
    assert result.exit_code == 0, result.output
    for name in names:
        alone = tmp_path / "alone"
        alone.mkdir(exist_ok=True)
        single = run("label", REAL / f"{name}.c3d", "--models", models, "--mocap", mocap,
                     "--out", alone / f"{name}.bvh")
        assert single.exit_code == 0, single.output
        assert (out / f"{name}.bvh").read_bytes() == (alone / f"{name}.bvh").read_bytes(), name
