"""BVH export: a fitted skeleton take, read back by two readers we did not write (bvhio and
Blender's own importer, headless), gives our joint positions within 1 mm (issue 5)."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import bvhio
import numpy as np
import pytest

import irmocap

UNIT_MM = 10.0  # the file is in centimetres
HERE = Path(__file__).resolve().parent


def world_from_bvh(p):
    """BVH (x, y, z) in file units -> world mm: the inverse of (x, y, z) -> (x, z, -y)."""
    p = np.asarray(p, dtype=float)
    return np.stack([p[..., 0], -p[..., 2], p[..., 1]], axis=-1) * UNIT_MM


@pytest.fixture(scope="module")
def take(tmp_path_factory):
    """Two seconds of the synthetic actor walking and waving, fitted, exported."""
    actor = irmocap.SyntheticActor()
    frames = []
    for motion in ("walking", "waving"):
        frames += [actor.pose(motion, f / 100.0)["markers_mm"] for f in range(100)]
    fitted = irmocap.SkeletonFitter(actor.models(), actor.config()).fit_trial(np.stack(frames))
    assert np.all(fitted["status"] == 0)
    path = tmp_path_factory.mktemp("bvh") / "take.bvh"
    irmocap.write_bvh(path, fitted["joints_mm"], fitted["rotations"], 100.0)
    # Compared where the fit has the whole skeleton: a joint whose parent is missing cannot be
    # placed by a hierarchy (the file then holds the last known rotation).
    joints = fitted["joints_mm"].copy()
    incomplete = np.isnan(joints).any(axis=(1, 2))
    assert incomplete.sum() < 10
    joints[incomplete] = np.nan
    return path, joints


def test_the_file_has_the_hanim_hierarchy_and_one_motion_line_per_frame(take):
    path, joints = take
    text = path.read_text()
    assert text.startswith("HIERARCHY\nROOT humanoidroot\n")
    for name in irmocap.JOINT_NAMES:
        assert f"JOINT {name}\n" in text or f"ROOT {name}\n" in text
    motion = text.split("MOTION\n")[1].splitlines()
    assert motion[0] == f"Frames: {joints.shape[0]}" and motion[1] == "Frame Time: 0.01"
    assert len(motion) == 2 + joints.shape[0]
    # The root and skullbase (its head moves against the vest) carry positions, the others rotations.
    assert text.count("CHANNELS 6") == 2
    assert re.search(r"JOINT skullbase\s*\{\s*OFFSET[^\n]*\n\s*CHANNELS 6 Xposition", text)
    assert all(len(line.split()) == 6 + 6 + 3 * 18 for line in motion[2:])


def test_refuses_to_overwrite_and_rejects_bad_arrays(take, tmp_path):
    path, joints = take
    rotations = np.tile(np.eye(3), (joints.shape[0], 20, 1, 1))
    with pytest.raises(irmocap.FileError, match="exists"):
        irmocap.write_bvh(path, joints, rotations, 100.0)
    with pytest.raises(ValueError, match=r"\(R, 20, 3, 3\)"):
        irmocap.write_bvh(tmp_path / "x.bvh", joints, rotations[:, :5], 100.0)
    with pytest.raises(ValueError, match="rate_hz"):
        irmocap.write_bvh(tmp_path / "x.bvh", joints, rotations, 0.0)
    assert not (tmp_path / "x.bvh").exists()


def joint_errors(positions_by_name, joints) -> np.ndarray:
    """Per frame and joint, the distance from our fitted joint (NaN where the fit has none)."""
    errors = []
    for j, name in enumerate(irmocap.JOINT_NAMES):
        errors.append(np.linalg.norm(positions_by_name[name] - joints[:, j], axis=1))
    return np.stack(errors, axis=1)


def test_bvhio_computes_our_joint_positions(take):
    path, joints = take
    root = bvhio.readAsHierarchy(str(path))
    positions = {name: np.zeros((joints.shape[0], 3)) for name in irmocap.JOINT_NAMES}
    for f in range(joints.shape[0]):
        root.loadPose(f)
        for joint, _, _ in root.layout():
            if joint.Name in positions:
                p = joint.PositionWorld
                positions[joint.Name][f] = world_from_bvh([p.x, p.y, p.z])
    errors = joint_errors(positions, joints)
    print(f"bvhio: max {np.nanmax(errors):.3f} mm, RMS {np.sqrt(np.nanmean(errors ** 2)):.3f} mm")
    assert np.nanmax(errors) < 1.0


def test_blender_imports_our_bvh_with_our_joint_positions(take, tmp_path):
    path, joints = take
    assert shutil.which("blender"), "Blender is not installed: scripts/install_deps.sh installs it (Debian 'blender')"
    out = tmp_path / "blender.json"
    run = subprocess.run(["blender", "-b", "--factory-startup", "--python", str(HERE / "blender_bvh_positions.py"), "--",
                          str(path), str(out)], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0 and out.exists(), run.stdout[-2000:] + run.stderr[-2000:]
    result = json.loads(out.read_text())
    frames = result["frames"]
    assert len(frames) == joints.shape[0]
    # Blender turns the BVH's Y up into its Z up: its coordinates are our world's, in file units.
    positions = {name: np.array([f[name] for f in frames]) * UNIT_MM for name in irmocap.JOINT_NAMES}
    errors = joint_errors(positions, joints)
    print(f"Blender: max {np.nanmax(errors):.3f} mm, RMS {np.sqrt(np.nanmean(errors ** 2)):.3f} mm")
    assert np.nanmax(errors) < 1.0


def test_blender_imports_our_bvh_at_human_size_and_its_frame_rate_with_the_settings_we_print(take, tmp_path):
    """Blender's default import makes a 160 m actor at 24 frames/s (the file is in cm at 100 Hz):
    the hint `export` and `label` print, `export --help` and the README give the settings, and with
    exactly those Blender makes an actor 1.5-2.1 m tall playing at the file's rate."""
    from click.testing import CliRunner

    from irmocap.cli import main
    from irmocap.cli.common import BVH_IMPORT_HINT

    assert BVH_IMPORT_HINT == "BVH is in cm: in Blender import with Scale 0.01 and 'Update Scene FPS'"
    scale = float(re.search(r"Scale ([0-9.]+)", BVH_IMPORT_HINT).group(1))
    help_text = " ".join(CliRunner().invoke(main, ["export", "--help"]).output.split())
    assert "Scale 0.01" in help_text and "'Update Scene FPS'" in help_text and "global_scale=0.01" in help_text
    readme = " ".join((HERE.parents[1] / "README.md").read_text().split())
    assert BVH_IMPORT_HINT in readme and "global_scale=0.01, update_scene_fps=True" in readme

    path, _ = take
    rate_hz = 1.0 / float(re.search(r"Frame Time: ([0-9.eE+-]+)", path.read_text()).group(1))
    assert shutil.which("blender"), "Blender is not installed: scripts/install_deps.sh installs it (Debian 'blender')"
    out = tmp_path / "blender.json"
    run = subprocess.run(["blender", "-b", "--factory-startup", "--python", str(HERE / "blender_bvh_positions.py"), "--",
                          str(path), str(out), str(scale), "1"], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0 and out.exists(), run.stdout[-2000:] + run.stderr[-2000:]
    result = json.loads(out.read_text())
    assert result["fps"] == pytest.approx(rate_hz) and rate_hz == 100.0
    heights = []
    for heads, tails in zip(result["frames"], result["tails"]):
        z = [p[2] for p in list(heads.values()) + list(tails.values())]
        heights.append(max(z) - min(z))  # Blender units: metres at this scale
    assert 1.5 <= np.median(heights) <= 2.1, np.median(heights)
