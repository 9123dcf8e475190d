"""The README's walk-through, line by line and in order, on built-in data only (issue 17): every
command must exit 0, the calibration and teaching steps included, and what they write must be
what the next line uses. The lines are taken from README.md itself, so the README cannot rot.

Paths under /tmp/ are moved into the test's own folder. The two commands that run until Ctrl-C
are bounded: `serve --loop` runs for 3 s instead, `ui` runs until its page answers (on a free
port) and is then stopped with Ctrl-C."""

from __future__ import annotations

import re
import shlex
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

import irmocap

README = Path(__file__).resolve().parents[2] / "README.md"
MARKER = "<!-- walkthrough"
IRMOCAP = Path(sys.executable).parent / "irmocap"
COMMAND_TIMEOUT_S = 300


def walkthrough_lines() -> list[list[str]]:
    """The walk-through block's commands (comments dropped), each split as the shell would."""
    text = README.read_text()
    assert MARKER in text, "README.md lost its walk-through marker"
    block = text[text.index(MARKER):]
    block = block[block.index("```sh\n") + len("```sh\n"):]
    block = block[:block.index("```")]
    return [words for words in (shlex.split(line, comments=True) for line in block.splitlines()) if words]


def in_folder(words: list[str], root: Path) -> list[str]:
    return [word.replace("/tmp/", f"{root}/") for word in words]


def run_ui_until_it_answers(args: list[str]) -> None:
    process = subprocess.Popen([str(IRMOCAP), *args, "--port", "0"], stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True)
    try:
        deadline, seen = time.monotonic() + 60, []
        address = None
        while address is None and time.monotonic() < deadline:
            line = process.stdout.readline()
            if not line:
                break
            seen.append(line)
            match = re.search(r"http://127\.0\.0\.1:\d+/\S*", line)
            address = match.group(0) if match else None
        assert address is not None, "irmocap ui printed no address:\n" + "".join(seen)
        with urllib.request.urlopen(address, timeout=10) as page:
            assert page.status == 200
    finally:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            process.kill()
            raise
    assert process.returncode in (0, 130), f"irmocap ui ended with {process.returncode} after Ctrl-C"


def test_every_line_of_the_walkthrough_runs_in_order_on_built_in_data(tmp_path):
    lines = walkthrough_lines()
    commands = [words[1] for words in lines]
    # The steps the issue names: calibration and teaching are part of the walk-through.
    for needed in ("demo", "record", "calibrate", "mask", "teach", "replay", "export", "label", "serve", "config",
                   "ui"):
        assert needed in commands, f"the walk-through lost its `irmocap {needed}` step"
    for words in lines:
        assert words[0] == "irmocap", f"not an irmocap command: {shlex.join(words)}"
        args = in_folder(words[1:], tmp_path)
        if args[0] == "ui":
            run_ui_until_it_answers(args)
            continue
        if "--loop" in args:
            args = [a for a in args if a != "--loop"] + ["--seconds", "3"]
        result = subprocess.run([str(IRMOCAP), *args], capture_output=True, text=True, timeout=COMMAND_TIMEOUT_S)
        assert result.returncode == 0, (f"`{shlex.join(words)}` exited {result.returncode}:\n"
                                        f"{result.stdout[-3000:]}\n{result.stderr[-3000:]}")

    # What the steps made is what a user expects of them.
    calibrated = irmocap.Rig.load(tmp_path / "calibration" / "rig.toml")
    truth = irmocap.Rig.load(tmp_path / "calibration" / "truth_rig.toml")
    for mine, true in zip(calibrated.cameras, truth.cameras):
        assert np.linalg.norm(np.asarray(mine.center) - true.center) < 2.0, mine.name  # mm, in the room frame
        assert mine.masked_pixels > 0, f"{mine.name}: the mask step left no masked pixel"
    assert [m.name for m in irmocap.load_models(tmp_path / "me" / "models.toml")] == ["head", "vest"]
    bvh = (tmp_path / "walk.bvh").read_text()
    assert "HIERARCHY" in bvh and "MOTION" in bvh
    assert irmocap.read_trc(tmp_path / "walk.trc")["positions_mm"].shape[1] == 20


def test_the_help_walkthrough_is_the_readmes():
    """`irmocap --help` walks through the same built-in takes: each of its lines is a line of the
    README's walk-through, so none names a folder with nothing behind it."""
    from click.testing import CliRunner

    from irmocap.cli import main

    help_text = CliRunner().invoke(main, ["--help"], prog_name="irmocap").output
    section = help_text[help_text.index("Example, the walk-through"):help_text.index("With cameras")]
    shown = [shlex.split(line) for line in section.splitlines() if line.strip().startswith("irmocap ")]
    readme = walkthrough_lines()
    assert len(shown) >= 8
    for words in shown:
        assert words in readme, f"`{shlex.join(words)}` is not a line of the README's walk-through"
