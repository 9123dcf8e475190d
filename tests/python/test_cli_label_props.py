"""Issue 20's Done-when: `irmocap label` on hockey_ti003.c3d feeds the subject's markers only (no
model outputs) and tracks the stick and the puck as props; the labelled C3D names every point as
its owner's ("Subject 8:l_hip", "Stick:Stick 1"). The subject is taught from the trial's first
frame (there is no static trial). Checked against the file's own labels, read with ezc3d."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import irmocap
from irmocap.cli import main

REAL = Path(__file__).resolve().parents[3] / "shared/data/real"
ezc3d = pytest.importorskip("ezc3d")


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args], prog_name="irmocap", catch_exceptions=False)


def row(output: str, name: str) -> str:
    line = next(line for line in output.splitlines() if line.strip().startswith(name))
    return line[len(line.split(name)[0]) + len(name):].strip(" │|")


def file_points(path: Path) -> dict[str, np.ndarray]:
    c3d = ezc3d.c3d(str(path))
    labels = [label.strip() for label in c3d["parameters"]["POINT"]["LABELS"]["value"]]
    data = np.transpose(c3d["data"]["points"][:3], (2, 1, 0)).astype(float)
    residuals = c3d["data"]["meta_points"]["residuals"][0].T
    data[(residuals < 0) | np.all(data == 0.0, axis=2)] = np.nan
    return {label: data[:, i] for i, label in enumerate(labels)}


def test_label_on_hockey_feeds_the_subjects_markers_and_tracks_stick_and_puck(tmp_path) -> None:
    trial = REAL / "hockey_ti003.c3d"
    if not trial.is_file():
        pytest.skip(f"{trial} not present")
    models, mocap, out = tmp_path / "models.toml", tmp_path / "subject8.mocap", tmp_path / "labelled.c3d"
    taught = run("teach", trial, "--markerset", "plug-in-gait", "--frame", 0, "--models", models, "--mocap", mocap)
    assert taught.exit_code == 0, taught.output
    labelled = run("label", trial, "--models", models, "--mocap", mocap, "--out", out)
    assert labelled.exit_code == 0, labelled.output
    output = labelled.output
    # 124 points: 39 of the subject, 6 + 1 of the props, 78 model outputs (76 segment points and
    # the centre of mass on the body and on the floor).
    assert row(output, "points in the trial") == "124"
    assert row(output, "model outputs left out") == "78"
    assert row(output, "subject Subject 8: markers") == "39"
    assert row(output, "props") == "Stick (rigid, 6 markers), Puck (1 marker)"
    # The actor is offered its 39 markers and whatever the props did not take (the puck's point).
    assert int(row(output, "markers fed per frame (max)")) <= 40
    assert float(row(output, "skeleton fitted").split()[0]) >= 95.0
    assert float(row(output, "prop Stick found").split()[0]) >= 99.0
    truth = file_points(trial)
    ours = file_points(out)
    joints = [label for label in ours if label.startswith("Subject 8:")]
    assert len(joints) == 20 and "Subject 8:l_hip" in joints
    # The stick's markers: the file's own points wherever it sees them (a hidden one where the
    # stick's pose puts it; the stick bends in the shot by up to 10 mm).
    for i in range(1, 7):
        errors = np.linalg.norm(ours[f"Stick:Stick {i}"] - truth[f"Stick {i}"], axis=1)
        assert np.mean(errors < 0.01) >= 0.97 and np.all(errors < 15.0), (i, np.mean(errors < 0.01), np.max(errors))
    # The puck: the file's own point wherever the file sees it (frames 0-224), and nothing invented after.
    seen = np.isfinite(truth["Puck"][:, 0])
    tracked = np.isfinite(ours["Puck:Puck"][:, 0])
    same = np.linalg.norm(ours["Puck:Puck"] - truth["Puck"], axis=1) < 0.01
    assert np.sum(same) >= 0.95 * np.sum(seen) and not np.any(tracked & ~seen)
