"""`irmocap config show|set|reset` on .mocap files: every parameter shown, values checked before
anything is written, reset asks first; bad input gives one sentence and a non-zero exit code."""

from __future__ import annotations

import os
import re
import subprocess
import sys

from click.testing import CliRunner

import irmocap
from irmocap.cli import main


def run(*args, input=None, columns=None):
    env = {"COLUMNS": None if columns is None else str(columns)}  # None: not a terminal (a file or a pipe)
    return CliRunner(env=env).invoke(main, [str(a) for a in args], input=input, prog_name="irmocap",
                                     catch_exceptions=False)


def actor_file(tmp_path):
    path = tmp_path / "actor.mocap"
    irmocap.SyntheticActor().config().save(path)
    return path


def test_help_explains_every_subcommand_with_an_example():
    for command in (["config"], ["config", "show"], ["config", "set"], ["config", "reset"]):
        result = run(*command, "--help")
        assert result.exit_code == 0 and "Example" in result.output, command


def test_show_prints_every_parameter(tmp_path):
    path = actor_file(tmp_path)
    result = run("config", "show", path)
    assert result.exit_code == 0
    config = irmocap.MocapConfig.load(path)
    names = [p["name"] for p in irmocap.MocapConfig.parameters() if p["name"] != "actor"]
    lines = result.output.splitlines()
    assert len(lines) == 1 + len(names)  # to a file: one line per parameter
    assert re.search(r"^  tolerance_mm\.arm\s+30 mm\s+arm accuracy", result.output, re.MULTILINE)
    assert re.search(r"^  spine\.vt10_fraction\s+0\.4\s", result.output, re.MULTILINE)  # not 0.40000000000000002
    assert "distances_mm.right.knee_ankle" in result.output and '"synthetic"' in lines[0]
    assert config.arm_accuracy_mm == 30


def separated(output: str, names: list[str]) -> list[str]:
    """The names not followed by two spaces or the end of their line (run into their value)."""
    return [n for n in names if not re.search(rf"^  {re.escape(n)}(  |$)", output, re.MULTILINE)]


def test_show_never_runs_a_name_into_its_value_at_any_width(tmp_path):
    """`tolerance_mm.segments.shoulder_elbow` (36 characters) once ran into its value ("...elbow0 mm")."""
    path = actor_file(tmp_path)
    names = [p["name"] for p in irmocap.MocapConfig.parameters() if p["name"] != "actor"]
    assert max(len(n) for n in names) >= 36
    for columns in (None, 200, 120, 100, 80, 60, 40, 30, 20, 10):
        result = run("config", "show", path, columns=columns)
        assert result.exit_code == 0
        assert not separated(result.output, names), (columns, separated(result.output, names), result.output)
        assert "shoulder_elbow0" not in result.output
        if columns is not None and columns >= 40:
            too_long = [line for line in result.output.splitlines() if len(line) > columns]
            assert not too_long, (columns, too_long)
    # The engine's own listing (the studio shows it) keeps the columns apart too.
    listing = irmocap.MocapConfig.load(path).listing()
    assert not separated(listing, names), listing


def test_show_fits_a_narrow_terminal_in_a_real_process(tmp_path):
    path = actor_file(tmp_path)
    env = {**os.environ, "COLUMNS": "40"}
    out = subprocess.run([sys.executable, "-c", "from irmocap.cli import main; main()", "config", "show", str(path)],
                         capture_output=True, text=True, timeout=60, env=env)
    assert out.returncode == 0, out.stderr
    assert "tolerance_mm.segments.shoulder_elbow\n" in out.stdout or "shoulder_elbow  0 mm" in out.stdout
    assert all(len(line) <= 40 for line in out.stdout.splitlines()), out.stdout


def test_set_changes_numbers_lists_and_flags(tmp_path):
    path = actor_file(tmp_path)
    result = run("config", "set", path, "tolerance_mm.arm=32.5", "head.rotation_deg=0,10,-5", "ik.enabled=false",
                 "distances_mm.left.elbow_wrist=245", "history.depth=7")
    assert result.exit_code == 0, result.output
    config = irmocap.MocapConfig.load(path)
    assert config.arm_accuracy_mm == 32.5
    assert list(config.head_rotation_deg) == [0.0, 10.0, -5.0]
    assert config.ik_enabled is False and config.left.elbow_wrist_mm == 245.0


def test_bad_values_change_nothing(tmp_path):
    path = actor_file(tmp_path)
    before = path.read_text()
    for assignment, message, code in (("tolerance_mm.arms=3", "no parameter 'tolerance_mm.arms'", 2),
                                      ("tolerance_mm.arm=wide", "must be a number", 2),
                                      ("head.rotation_deg=1,2", "3 numbers", 2),
                                      ("ik.enabled=maybe", "true or false", 2),
                                      ("tolerance_mm.arm", "not KEY=VALUE", 2),
                                      ("tolerance_mm.arm=-5", "unchanged", 1)):
        result = run("config", "set", path, "tolerance_mm.leg=55", assignment)
        assert result.exit_code == code, (assignment, result.output)
        assert message in result.output, (assignment, result.output)
        assert path.read_text() == before


def test_reset_asks_before_it_acts(tmp_path):
    path = actor_file(tmp_path)
    run("config", "set", path, "tolerance_mm.arm=20")
    declined = run("config", "reset", path, input="n\n")
    assert declined.exit_code == 0 and "nothing changed" in declined.output
    assert irmocap.MocapConfig.load(path).arm_accuracy_mm == 20.0
    accepted = run("config", "reset", path, input="y\n")
    assert accepted.exit_code == 0 and "Reset every parameter" in accepted.output
    config = irmocap.MocapConfig.load(path)
    assert config.arm_accuracy_mm == irmocap.MocapConfig().arm_accuracy_mm
    assert config.actor == irmocap.SyntheticActor().config().actor  # the actor's name is kept
    created = run("config", "reset", tmp_path / "new.mocap")  # a new file needs no confirmation
    assert created.exit_code == 0 and (tmp_path / "new.mocap").exists()


def test_missing_and_malformed_files(tmp_path):
    missing = run("config", "show", tmp_path / "none.mocap")
    assert missing.exit_code == 1 and "does not exist" in missing.output and "config reset" in missing.output
    bad = tmp_path / "bad.mocap"
    bad.write_text("format = 'irmocap.mocap/1'\n[tolerance_mm]\narm = 'wide'\n")
    result = run("config", "show", bad)
    assert result.exit_code == 1 and "arm" in result.output
