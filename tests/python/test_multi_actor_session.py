"""Issue 20: several actors in one Session and on the CLI (--actor NAME=models.toml,actor.mocap).
Two synthetic actors walk side by side, 1 m apart, rendered for the thesis' three cameras and
replayed: each actor's skeleton on its own markers, no marker in both, one BVH per actor."""

from __future__ import annotations

import bvhio
import numpy as np
import pytest
from click.testing import CliRunner

import irmocap
from duet_scene import actor_args, write_duet
from irmocap.cli import main

FPS = 60.0
FRAMES = 40
APART_MM = 1000.0
UNIT_MM = 10.0  # BVH files are in centimetres


@pytest.fixture(scope="module")
def duet(tmp_path_factory):
    """(folder, truth {name: (F, 20, 3)}): the two actors' session (duet_scene)."""
    folder = tmp_path_factory.mktemp("duet")
    return folder, write_duet(folder, FRAMES, FPS, cameras=3, apart_mm=APART_MM)


def points_of(fc, name: str) -> set[int]:
    fit = fc.skeleton_fits[name]
    points = {p for p in fit.labels.values()}
    for model_name, match in fc.models.items():
        if model_name.startswith(f"{name}:") and match.found:
            points |= {int(p) for p in match.point_of_marker if p >= 0}
    return points


def test_session_fits_every_actor_on_its_own_markers(duet) -> None:
    folder, truth = duet
    actors = [("a", folder / "a.toml", folder / "a.mocap"), ("b", folder / "b.toml", folder / "b.mocap")]
    complete = {"a": 0, "b": 0}
    near = {"a": 0, "b": 0}
    frames = 0
    with irmocap.Session(source=f"replay:{folder / 'rec'}", actors=actors) as s:
        assert s.actor_names == ["a", "b"]
        assert "mocap" in s.module_names and "track" not in s.module_names
        for fc in s:
            frames += 1
            assert list(fc.skeletons) == ["a", "b"]
            assert sorted(fc.models) == ["a:head", "a:vest", "b:head", "b:vest"]
            # fc.skeleton: the first actor's.
            np.testing.assert_array_equal(fc.skeleton.positions_mm, fc.skeletons["a"].positions_mm)
            assert not points_of(fc, "a") & points_of(fc, "b"), f"frame {fc.index}: a marker in both actors"
            for name in ("a", "b"):
                skeleton = fc.skeletons[name]
                complete[name] += skeleton.is_complete
                wrist = skeleton["l_wrist"]
                expected = truth[name][fc.index, irmocap.JOINT_NAMES.index("l_wrist")]
                near[name] += wrist is not None and np.linalg.norm(wrist - expected) < 5.0
    assert frames == FRAMES
    for name in ("a", "b"):
        assert complete[name] >= FRAMES - 3, f"{name}: complete in {complete[name]} of {FRAMES}"
        assert near[name] >= FRAMES - 3, f"{name}: left wrist on its own marker in {near[name]} of {FRAMES}"


def test_actors_as_a_dict_of_configs_and_bad_actors_refused(duet) -> None:
    folder, _ = duet
    a = irmocap.SyntheticActor()
    actors = {"b": (folder / "b.toml", folder / "b.mocap"), "a": (a.models(), a.config())}
    with irmocap.Session(source=f"replay:{folder / 'rec'}", actors=actors) as s:
        fc = next(iter(s))
        assert list(fc.skeletons) == ["b", "a"] and fc.skeleton_fits["b"].fitted
    with pytest.raises(TypeError, match=r"\(name, models, mocap\)"):
        irmocap.Session(source=f"replay:{folder / 'rec'}", actors=[("a", folder / "a.toml")])
    with pytest.raises(ValueError, match="either actors or models"):  # models beside actors are props; mocap is not
        irmocap.Session(source=f"replay:{folder / 'rec'}", actors=actors, models=folder / "a.toml",
                        mocap=folder / "a.mocap")


def test_a_session_of_one_actor_has_one_skeleton_named_actor(duet) -> None:
    folder, _ = duet
    with irmocap.Session(source=f"replay:{folder / 'rec'}", models=folder / "a.toml", mocap=folder / "a.mocap") as s:
        assert s.actor_names == []
        fc = next(iter(s))
        assert list(fc.skeletons) == ["actor"]
        np.testing.assert_array_equal(fc.skeletons["actor"].positions_mm, fc.skeleton.positions_mm)


def test_one_actor_in_actors_gives_the_skeletons_of_the_single_actor_path_bit_for_bit(duet) -> None:
    folder, _ = duet

    def skeletons(**session) -> np.ndarray:
        with irmocap.Session(source=f"replay:{folder / 'rec'}", **session) as s:
            return np.stack([fc.skeleton.positions_mm.copy() for fc in s])

    single = skeletons(models=folder / "a.toml", mocap=folder / "a.mocap")
    several = skeletons(actors=[("a", folder / "a.toml", folder / "a.mocap")])
    assert single.shape == (FRAMES, 20, 3)
    np.testing.assert_array_equal(single, several)


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args], prog_name="irmocap", catch_exceptions=False)


def test_cli_replay_reports_every_actor(duet) -> None:
    folder, _ = duet
    result = run("replay", folder / "rec", *actor_args(folder))
    assert result.exit_code == 0, result.output
    for name in ("a", "b"):
        assert f"skeleton {name} fitted" in result.output and f"skeleton {name} complete" in result.output


@pytest.mark.parametrize("bad, words", [
    ("a", "is not NAME=models.toml,actor.mocap"),
    ("a=models.toml", "is not NAME=models.toml,actor.mocap"),
    ("=m.toml,a.mocap", "is not NAME=models.toml,actor.mocap"),
    ("a=m.toml,", "is not NAME=models.toml,actor.mocap"),
])
def test_cli_a_malformed_actor_is_a_bad_option(duet, bad, words) -> None:
    folder, _ = duet
    result = run("replay", folder / "rec", "--actor", bad)
    assert result.exit_code == 2
    assert words in result.output and "Traceback" not in result.output


def test_cli_actor_errors(duet) -> None:
    folder, _ = duet
    twice = run("replay", folder / "rec", "--actor", f"a={folder / 'a.toml'},{folder / 'a.mocap'}",
                "--actor", f"a={folder / 'b.toml'},{folder / 'b.mocap'}")
    assert twice.exit_code == 2 and "two actors are called 'a'" in twice.output
    missing = run("replay", folder / "rec", "--actor", f"a={folder / 'nope.toml'},{folder / 'a.mocap'}")
    assert missing.exit_code == 1 and "--actor a: its models" in missing.output and "does not exist" in missing.output
    both = run("replay", folder / "rec", *actor_args(folder), "--models", folder / "a.toml", "--mocap",
               folder / "a.mocap")
    assert both.exit_code == 2 and "not both" in both.output


def world_from_bvh(p):
    """BVH (x, y, z) in centimetres -> world mm: the inverse of (x, y, z) -> (x, z, -y)."""
    p = np.asarray(p, dtype=float)
    return np.stack([p[..., 0], -p[..., 2], p[..., 1]], axis=-1) * UNIT_MM


def test_cli_export_writes_one_bvh_per_actor_that_bvhio_reads(duet, tmp_path) -> None:
    folder, truth = duet
    result = run("export", folder / "rec", *actor_args(folder), "--out", tmp_path / "duet.bvh")
    assert result.exit_code == 0, result.output
    assert not (tmp_path / "duet.bvh").exists()
    knee = irmocap.JOINT_NAMES.index("l_knee")
    for name in ("a", "b"):
        path = tmp_path / f"duet_{name}.bvh"
        assert path.is_file(), result.output
        root = bvhio.readAsHierarchy(str(path))
        errors = []
        for f in range(5, FRAMES):
            root.loadPose(f)
            for joint, _, _ in root.layout():
                if joint.Name == "l_knee":
                    p = joint.PositionWorld
                    errors.append(np.linalg.norm(world_from_bvh([p.x, p.y, p.z]) - truth[name][f, knee]))
        # Each file holds its own actor: the other's knee is 1 m away.
        assert len(errors) == FRAMES - 5 and np.median(errors) < 10.0, f"{name}: {np.median(errors):.1f} mm"


def test_batch_plans_every_actor_and_refuses_what_cannot_work(duet, tmp_path) -> None:
    from irmocap.batches import plan_batch

    folder, _ = duet
    actors = [("a", folder / "a.toml", folder / "a.mocap"), ("b", folder / "b.toml", folder / "b.mocap")]
    (plan,) = plan_batch("export", [folder / "rec"], tmp_path, formats=["bvh"], actors=actors)
    assert plan.arguments[plan.arguments.index("--actor") + 1] == f"a={folder / 'a.toml'},{folder / 'a.mocap'}"
    assert plan.arguments.count("--actor") == 2 and "--models" not in plan.arguments
    assert [p.name for p in plan.outputs] == ["rec_a.bvh", "rec_b.bvh"]
    (trc,) = plan_batch("export", [folder / "rec"], tmp_path, formats=["trc", "raw"], actors=actors)
    assert [p.name for p in trc.outputs] == ["rec.trc", "rec_a.raw", "rec_b.raw"]
    (labelled,) = plan_batch("label", [folder / "rec.c3d"], tmp_path, formats=["bvh"], actors=actors)
    assert labelled.arguments.count("--actor") == 2 and [p.name for p in labelled.outputs] == ["rec_a.bvh", "rec_b.bvh"]
    (labelled,) = plan_batch("label", [folder / "rec.c3d"], tmp_path, formats=["c3d"], actors=actors)
    assert [p.name for p in labelled.outputs] == ["rec.c3d"]
    (tmp_path / "rec_b.bvh").write_text("")
    with pytest.raises(FileExistsError, match="rec_b.bvh"):
        plan_batch("export", [folder / "rec"], tmp_path, formats=["bvh"], actors=actors)


def test_batch_export_with_actors_writes_one_bvh_per_actor(duet, tmp_path) -> None:
    pytest.importorskip("distributed")
    folder, _ = duet
    result = run("batch", "export", folder / "rec", *actor_args(folder), "--format", "bvh", "--out", tmp_path,
                 "--workers", 1)
    assert result.exit_code == 0, result.output
    assert (tmp_path / "rec_a.bvh").is_file() and (tmp_path / "rec_b.bvh").is_file()
    assert "skeleton b fitted" in (tmp_path / "rec.export.txt").read_text()


def test_cli_min_complete_judges_every_actor(duet, tmp_path) -> None:
    """An actor whose suit is not in the volume (cap and vest 1.4 times as large as any here) is never
    fitted: --min-complete fails the replay though the other actor is complete."""
    folder, _ = duet
    models = []
    for m in irmocap.SyntheticActor().models():
        markers = m.markers_mm.mean(axis=0) + 1.4 * (m.markers_mm - m.markers_mm.mean(axis=0))
        models.append(irmocap.RigidModel(m.name, markers, m.tolerance_mm, m.position_marker, m.marker_names,
                                         m.max_tilt_deg, m.marker_slack_mm, m.skin_drift_mm))
    irmocap.save_models(tmp_path / "c.toml", models)
    absent = ["--actor", f"c={tmp_path / 'c.toml'},{folder / 'a.mocap'}"]
    ok = run("replay", folder / "rec", "--actor", f"a={folder / 'a.toml'},{folder / 'a.mocap'}", "--min-complete", 50)
    assert ok.exit_code == 0, ok.output
    low = run("replay", folder / "rec", "--actor", f"a={folder / 'a.toml'},{folder / 'a.mocap'}", *absent,
              "--min-complete", 50)
    assert low.exit_code == 3, low.output
    assert "skeleton c fitted" in low.output


def test_cli_export_c3d_names_every_actors_markers_and_joints_for_ezc3d(duet, tmp_path) -> None:
    ezc3d = pytest.importorskip("ezc3d")
    folder, truth = duet
    result = run("export", folder / "rec", *actor_args(folder), "--out", tmp_path / "duet.c3d")
    assert result.exit_code == 0, result.output
    c3d = ezc3d.c3d(str(tmp_path / "duet.c3d"))
    labels = c3d["parameters"]["POINT"]["LABELS"]["value"]
    assert "a:vest:back" in labels and "b:vest:back" in labels  # "<actor>:<model>:<marker>"
    points = np.transpose(c3d["data"]["points"][:3], (2, 1, 0)).astype(float)  # (frames, points, 3)
    assert points.shape[0] == FRAMES
    for name in ("a", "b"):
        joint = labels.index(f"{name}:l_knee")
        errors = np.linalg.norm(points[5:, joint] - truth[name][5:, irmocap.JOINT_NAMES.index("l_knee")], axis=1)
        assert np.nanmedian(errors) < 5.0, f"{name}: {np.nanmedian(errors):.1f} mm"
    assert sum(label.endswith(":l_knee") for label in labels) == 2 and "l_knee" not in labels


def test_cli_export_trc_csm_hold_every_actor_and_raw_one_each(duet, tmp_path) -> None:
    """TRC and CSM name every actor's joints "NAME:joint" (read back with the readers); RAW holds one
    skeleton, so --out X.raw is written once per actor."""
    folder, truth = duet
    outs = [tmp_path / "duet.trc", tmp_path / "duet.csm", tmp_path / "duet.raw"]
    result = run("export", folder / "rec", *actor_args(folder), *[a for o in outs for a in ("--out", o)])
    assert result.exit_code == 0, result.output
    knee = irmocap.JOINT_NAMES.index("l_knee")
    for read in (irmocap.read_trc(tmp_path / "duet.trc"), irmocap.read_csm(tmp_path / "duet.csm")):
        labels = list(read["labels"])
        assert labels == [f"{name}:{joint}" for name in ("a", "b") for joint in irmocap.JOINT_NAMES], labels[:3]
        points = np.asarray(read["positions_mm"])
        assert points.shape[0] == FRAMES
        for name in ("a", "b"):
            errors = np.linalg.norm(points[5:, labels.index(f"{name}:l_knee")] - truth[name][5:, knee], axis=1)
            assert np.nanmedian(errors) < 5.0, f"{name}: {np.nanmedian(errors):.1f} mm"
    assert not (tmp_path / "duet.raw").exists()
    for name in ("a", "b"):
        joints = np.asarray(irmocap.read_raw(tmp_path / f"duet_{name}.raw"))  # (records, 20, 3) mm
        errors = np.linalg.norm(joints[5:, knee] - truth[name][5:, knee], axis=1)
        assert len(joints) == FRAMES and np.nanmedian(errors) < 5.0, f"{name}: {np.nanmedian(errors):.1f} mm"
