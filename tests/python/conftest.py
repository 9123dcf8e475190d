"""Shared fixtures: simulator sessions rendered once per test run from the real walking trial."""

from __future__ import annotations

from pathlib import Path

import pytest

import irmocap
from irmocap import simulate

def volume_options() -> irmocap.ReconstructorOptions:
    return simulate.walking_volume_options()


@pytest.fixture(scope="session")
def walk_2cam(tmp_path_factory) -> Path:
    """The real walking trial seen by the thesis' two nearly parallel VGA cameras (14 mm markers)."""
    return simulate.render_walking_session(tmp_path_factory.mktemp("walk") / "walk_2cam", num_cameras=2)


@pytest.fixture(scope="session")
def walk_4cam(tmp_path_factory) -> Path:
    return simulate.render_walking_session(tmp_path_factory.mktemp("walk") / "walk_4cam", num_cameras=4)


@pytest.fixture(scope="session")
def small_session(tmp_path_factory) -> Path:
    """40 frames of the walk, 2 cameras, PNG: for contract and error tests."""
    return simulate.render_walking_session(tmp_path_factory.mktemp("small") / "rec", num_cameras=2, max_frames=40)
