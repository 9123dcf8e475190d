"""TRC through irmocap's reader and writer, checked with a plain tab-separated parse of the files."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

import irmocap

REAL = Path(__file__).resolve().parents[3] / "shared/data/real"


def plain_rows(path: Path) -> list[list[str]]:
    with open(path, newline="") as f:
        return list(csv.reader(f, delimiter="\t"))


def test_what_we_write_is_a_tab_separated_trc(tmp_path) -> None:
    positions = np.arange(2 * 3 * 3, dtype=float).reshape(2, 3, 3) * 10.5
    positions[1, 2] = np.nan
    path = tmp_path / "ours.trc"
    irmocap.write_trc(path, ["A", "B", "C"], positions, 50.0)
    rows = plain_rows(path)
    assert rows[0][:3] == ["PathFileType", "4", "(X/Y/Z)"]
    header = dict(zip(rows[1], rows[2]))
    assert float(header["DataRate"]) == 50.0 and int(header["NumFrames"]) == 2
    assert int(header["NumMarkers"]) == 3 and header["Units"] == "mm"
    assert [rows[3][k] for k in (2, 5, 8)] == ["A", "B", "C"]
    first = [float(v) for v in rows[6][2:11]]
    np.testing.assert_allclose(first, positions[0].ravel())
    assert rows[7][8:11] == ["", "", ""], "a missing marker is empty fields"
    back = irmocap.read_trc(path)
    np.testing.assert_allclose(back["positions_mm"], positions, equal_nan=True)
    with pytest.raises(irmocap.FileError, match="exists"):
        irmocap.write_trc(path, ["A", "B", "C"], positions, 50.0)


def test_our_reader_agrees_with_a_plain_parse_of_the_real_files() -> None:
    path = REAL / "T.trc"
    if not path.is_file():
        pytest.skip(f"{path} not present")
    ours = irmocap.read_trc(path)
    rows = plain_rows(path)
    labels = [v for v in rows[3][2:] if v.strip()]
    assert ours["labels"] == labels
    data = [r for r in rows[5:] if r and r[0].strip()]
    assert ours["positions_mm"].shape == (len(data), len(labels), 3)
    for f, row in enumerate(data):
        values = np.array([float(v) if v.strip() else np.nan for v in row[2 : 2 + 3 * len(labels)]])
        np.testing.assert_allclose(ours["positions_mm"][f].ravel(), values, equal_nan=True)


def test_raw_skeleton_export_round_trips(tmp_path) -> None:
    """The thesis' RAW format: a self-explaining header, the record count, 'x y z' per joint."""
    actor = irmocap.SyntheticActor()
    fitter = irmocap.SkeletonFitter(actor.models(), actor.config())
    trial = fitter.fit_trial(np.stack([actor.pose("walking", f / 60.0)["markers_mm"] for f in range(12)]))
    joints = trial["joints_mm"]
    joints[3, irmocap.JOINT_NAMES.index("l_wrist")] = np.nan
    path = tmp_path / "take.raw"
    irmocap.write_raw(path, joints, rate_hz=60.0)
    lines = [line for line in path.read_text().splitlines() if not line.startswith("#")]
    assert lines[0] == "12" and len(lines) == 1 + 12 * 20
    assert lines[1 + 3 * 20 + irmocap.JOINT_NAMES.index("l_wrist")] == "nan nan nan"
    np.testing.assert_allclose(irmocap.read_raw(path), joints, atol=5e-4, equal_nan=True)
    assert irmocap.raw_capacity(1 << 20) > 1000


def test_pyomeca_reads_our_trc(tmp_path) -> None:
    """A TRC reader we did not write (pyomeca, PyPI) gets our labels, rate and every sample."""
    from pyomeca import Markers

    actor = irmocap.SyntheticActor()
    poses = [actor.pose("walking", f / 100.0) for f in range(25)]
    labels = list(poses[0]["labels"])
    positions = np.stack([p["markers_mm"] for p in poses])
    positions[3, 2] = np.nan  # a marker missing in one frame
    path = tmp_path / "walk.trc"
    irmocap.write_trc(path, labels, positions, 100.0)
    markers = Markers.from_trc(path, pandas_kwargs={"sep": "\t"})  # TRC is tab-separated
    assert list(markers.channel.values) == labels
    assert markers.attrs["rate"] == 100.0
    theirs = np.moveaxis(markers.values[:3], 0, -1).transpose(1, 0, 2)  # (axis, marker, frame) -> (frame, marker, axis)
    np.testing.assert_allclose(theirs, positions, atol=5e-6, equal_nan=True)
    assert np.isnan(theirs[3, 2]).all() and not np.isnan(theirs[2, 2]).any()
