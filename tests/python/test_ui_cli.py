"""`irmocap ui`: help with an example, and the bad-input paths with their messages and exit codes."""

from __future__ import annotations

from click.testing import CliRunner

from irmocap.cli import main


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
