"""A full disk for the export tests: a tiny tmpfs mounted in a private mount namespace
(`unshare -m`, root here and in CI), with export_on_tiny_disk.py running a session onto it."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent

needs_unshare = pytest.mark.skipif(shutil.which("unshare") is None, reason="needs util-linux unshare")


def export_on_tiny_disk(kind: str, session_folder: Path, tmp_path: Path, size: str = "8k") -> tuple[dict, Path]:
    """Runs the `kind` export (raw, trc, c3d) of the session onto a `size` tmpfs; returns the
    script's JSON result and the path the frames kept in memory were written to afterwards."""
    tiny, elsewhere = tmp_path / "tiny", tmp_path / f"elsewhere.{kind}"
    tiny.mkdir()
    script = (f"mount -t tmpfs -o size={size} tmpfs {tiny} && "
              f"{sys.executable} {HERE / 'export_on_tiny_disk.py'} {kind} {session_folder} {tiny} {elsewhere}")
    run = subprocess.run(["unshare", "-m", "sh", "-c", script], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]
    return json.loads(run.stdout.strip().splitlines()[-1]), elsewhere
