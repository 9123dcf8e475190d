"""`irmocap ui`: help with an example, the bad-input paths with their messages and exit codes, and
where the RAW exports go."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import urllib.request

from click.testing import CliRunner

from irmocap.cli import main
from irmocap.ui.access import TOKEN_HEADER


def run(*args: str):
    return CliRunner().invoke(main, [str(a) for a in args], prog_name="irmocap", catch_exceptions=False)


def test_help_explains_the_studio_with_an_example():
    result = run("ui", "--help")
    assert result.exit_code == 0
    assert "Example" in result.output and "irmocap ui recordings/take1" in result.output
    for option in ("--models", "--mocap", "--port", "--host", "--speed", "--max-hz"):
        assert option in result.output
    assert "ui" in run("--help").output


def test_a_missing_replay_folder_is_named_with_exit_code_1(tmp_path):
    result = run("ui", tmp_path / "no-such-take")
    assert result.exit_code == 1
    assert "no-such-take does not exist" in result.output
    assert "session folder" in result.output


def test_a_folder_that_is_not_a_session_is_refused(tmp_path):
    result = run("ui", f"replay:{tmp_path}")
    assert result.exit_code == 1
    assert "no session.toml" in result.output


def test_an_actor_without_models_is_refused(tmp_path):
    (tmp_path / "session.toml").write_text('format = "irmocap.session/1"\n')
    (tmp_path / "actor.mocap").write_text('format = "irmocap.mocap/1"\n')
    result = run("ui", tmp_path, "--mocap", tmp_path / "actor.mocap")
    assert result.exit_code == 1
    assert "--mocap needs --models" in result.output


def test_a_bad_port_is_a_usage_error():
    for port in ("70000", "eighty"):
        result = run("ui", "somewhere", "--port", port)
        assert result.exit_code == 2, port
        assert "--port" in result.output


def test_exports_that_is_a_file_is_a_usage_error(small_session, tmp_path):
    (tmp_path / "exports").write_text("a file")
    result = run("ui", small_session, "--exports", tmp_path / "exports")
    assert result.exit_code == 2
    assert "--exports" in result.output and "is a file" in result.output


def test_the_studio_says_where_the_raw_exports_go(small_session, tmp_path):
    """`irmocap ui --exports DIR` prints the folder and serves it to the page (the export panel shows it);
    without it a replay's exports go into the take's exports/ folder."""
    for extra, expected in ((["--exports", str(tmp_path / "raw")], tmp_path / "raw"), ([], small_session / "exports")):
        process = subprocess.Popen([sys.executable, "-c", "from irmocap.cli import main; main()", "ui", str(small_session),
                                    "--port", "0", "--workdir", str(tmp_path), *extra],
                                   stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                   env={**os.environ, "COLUMNS": "300"})
        try:
            lines: list[str] = []
            while not any("RAW exports to" in line for line in lines):
                line = process.stdout.readline()
                assert line, "".join(lines)
                lines.append(line)
            url = next(line.strip() for line in lines if "?token=" in line)
            assert f"RAW exports to {expected.resolve()};" in "".join(lines)
            token = url.split("token=")[1]
            request = urllib.request.Request(url.split("?")[0] + "api/state", headers={TOKEN_HEADER: token})
            with urllib.request.urlopen(request, timeout=30) as response:
                assert json.loads(response.read())["exports_dir"] == str(expected.resolve())
        finally:
            process.terminate()
            process.wait(timeout=30)
