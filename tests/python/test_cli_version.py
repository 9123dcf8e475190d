"""`irmocap --version` names the optional engines of this build (issue 18, item 5): Aravis, Cyclone DDS and
libdeflate, each chosen at configure time (IRMOCAP_WITH_<NAME>)."""

from __future__ import annotations

import re

from click.testing import CliRunner

import irmocap
from irmocap.cli import main


def test_version_reports_every_optional_engine_as_built() -> None:
    result = CliRunner().invoke(main, ["--version"])
    assert result.exit_code == 0, result.output
    assert result.output.startswith(f"irmocap {irmocap.__version__}\n")
    features = irmocap.build_features()
    assert sorted(features) == ["aravis", "dds", "libdeflate"]
    for name, feature in features.items():
        line = re.search(rf"^  {name}: (yes|no) - (.*)$", result.output, re.MULTILINE)
        assert line, result.output
        assert line.group(1) == ("yes" if feature["enabled"] else "no")
        assert line.group(2) == feature["description"]


def test_the_features_match_what_the_extension_can_do() -> None:
    features = irmocap.build_features()
    # Built with Aravis: its fake camera can be listed; without: the call says what is missing.
    if features["aravis"]["enabled"]:
        assert "Aravis 0.8" in features["aravis"]["description"]
    else:
        try:
            irmocap.list_aravis_cameras()
        except RuntimeError as error:
            assert "built without Aravis" in str(error)
        else:
            raise AssertionError("list_aravis_cameras worked in a build without Aravis")
        # The command says it in one line (exit 1), no traceback.
        result = CliRunner().invoke(main, ["cameras"])
        assert result.exit_code == 1 and "built without Aravis" in result.output, result.output
    assert ("(Cyclone DDS 0." in features["dds"]["description"]) == features["dds"]["enabled"]
    # The "dds" source scheme exists exactly when DDS is built (the registry's error lists the schemes).
    try:
        irmocap.Session(source="nosuchscheme:x")
    except ValueError as error:
        assert ('"dds:domain=<N>?cameras=cam0,cam1"' in str(error)) == features["dds"]["enabled"], str(error)
    else:
        raise AssertionError("an unknown scheme opened")


def test_the_cli_runs_as_a_module() -> None:
    """`python -m irmocap.cli` works like the `irmocap` script (it had no __main__.py)."""
    import subprocess
    import sys

    result = subprocess.run([sys.executable, "-m", "irmocap.cli", "--version"], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith(f"irmocap {irmocap.__version__}\n"), result.stdout
