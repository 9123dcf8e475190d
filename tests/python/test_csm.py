"""CSM (character studio marker file): written by us, read by assimp (a reader we did not write)
and by our own reader; joint positions as well as labelled markers."""

from __future__ import annotations

import shutil
import subprocess
from xml.etree import ElementTree

import numpy as np
import pytest

import irmocap


@pytest.fixture(scope="module")
def walk():
    actor = irmocap.SyntheticActor()
    poses = [actor.pose("walking", f / 60.0) for f in range(30)]
    positions = np.stack([p["markers_mm"] for p in poses])
    positions[4, 1] = np.nan  # one dropout
    return list(poses[0]["labels"]), positions


def test_assimp_reads_our_csm(walk, tmp_path):
    """assimp's own CSM importer (the `assimp` tool from Debian's assimp-utils) dumps what it read
    as XML: every marker track, its frame numbers and its positions."""
    assert shutil.which("assimp"), "assimp is not installed: scripts/install_deps.sh installs it (Debian 'assimp-utils')"
    labels, positions = walk
    path = tmp_path / "walk.csm"
    irmocap.write_csm(path, labels, positions, 60.0)
    dump = tmp_path / "walk.assxml"
    run = subprocess.run(["assimp", "dump", str(path), str(dump)], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stdout[-1000:] + run.stderr[-1000:]
    animation = ElementTree.parse(dump).getroot().find(".//Animation")
    assert float(animation.get("tick_cnt")) == pytest.approx(60.0)
    tracks = animation.findall(".//NodeAnim")
    assert [t.get("node") for t in tracks] == labels
    for m, track in enumerate(tracks):
        keys = track.findall("./PositionKeyList/PositionKey")
        frames = np.array([float(k.get("time")) for k in keys])
        values = np.array([[float(v) for v in k.text.split()] for k in keys])
        seen = ~np.isnan(positions[:, m, 0])
        np.testing.assert_array_equal(frames, np.flatnonzero(seen) + 1)  # frame numbers from 1; DROPOUT skipped
        np.testing.assert_allclose(values, positions[seen, m], atol=1e-3)  # assimp keeps float32


def test_our_reader_round_trips_and_joints_can_be_written_too(walk, tmp_path):
    labels, positions = walk
    path = tmp_path / "walk.csm"
    irmocap.write_csm(path, labels, positions, 60.0, first_frame=10)
    back = irmocap.read_csm(path)
    assert back["labels"] == labels and back["rate_hz"] == 60.0 and back["first_frame"] == 10
    np.testing.assert_allclose(back["positions_mm"], positions, atol=5e-6, equal_nan=True)
    text = path.read_text()
    assert "$Order\n" in text and "$Points\n" in text and " DROPOUT" in text
    with pytest.raises(irmocap.FileError, match="exists"):
        irmocap.write_csm(path, labels, positions, 60.0)
    joints = np.zeros((3, 20, 3))
    irmocap.write_csm(tmp_path / "joints.csm", list(irmocap.JOINT_NAMES), joints, 100.0)
    assert irmocap.read_csm(tmp_path / "joints.csm")["labels"] == list(irmocap.JOINT_NAMES)


def test_bad_input_is_refused_with_a_message(tmp_path):
    with pytest.raises(ValueError, match="whitespace"):
        irmocap.write_csm(tmp_path / "a.csm", ["left knee"], np.zeros((1, 1, 3)), 60.0)
    with pytest.raises(ValueError, match="rate_hz"):
        irmocap.write_csm(tmp_path / "a.csm", ["K"], np.zeros((1, 1, 3)), 0.0)
    (tmp_path / "bad.csm").write_text("$Rate 60\n$Order\nA B\n$Points\n1 0 0 0 1 2\n")
    with pytest.raises(irmocap.FileError, match="bad.csm:5"):
        irmocap.read_csm(tmp_path / "bad.csm")
    (tmp_path / "none.csm").write_text("hello\n")
    with pytest.raises(irmocap.FileError, match="not a CSM file"):
        irmocap.read_csm(tmp_path / "none.csm")
    assert not (tmp_path / "a.csm").exists()
