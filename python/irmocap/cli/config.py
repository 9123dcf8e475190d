"""``irmocap config show|set|reset``: the actor's ``.mocap`` file (SYSTEM.md §6), as the thesis'
MoCap window edits it: "view all parameters", change one, or go back to the defaults."""

from __future__ import annotations

import json
import os
import tempfile
import tomllib
from pathlib import Path

import click
import tomli_w

from .. import _core
from .common import console, friendly_errors


@click.group()
def config() -> None:
    """Show, change or reset an actor's .mocap configuration.

    \b
    Example:
      irmocap config show actor.mocap
      irmocap config set actor.mocap tolerance_mm.arm=30 head.rotation_deg=0,10,0
      irmocap config reset actor.mocap
    """


def _load(path: Path) -> _core.MocapConfig:
    if not path.exists():
        raise click.ClickException(f"{path} does not exist: create one with `irmocap config reset {path}`")
    return _core.MocapConfig.load(path)


@config.command()
@click.argument("mocap", type=click.Path(path_type=Path))
@friendly_errors
def show(mocap: Path) -> None:
    """Print every parameter with its value and meaning (the thesis' "view all parameters").

    \b
    Example:
      irmocap config show actor.mocap > parameters.txt
    """
    click.echo(_load(mocap).listing())


def _parse_value(key: str, text: str, current):
    """`text` as the type of the parameter's current value."""
    try:
        if isinstance(current, bool):
            if text.lower() not in ("true", "false", "1", "0", "yes", "no", "on", "off"):
                raise ValueError
            return text.lower() in ("true", "1", "yes", "on")
        if isinstance(current, (int, float)):  # TOML writes 40.0 as 40: the engine checks which it needs
            number = float(text)
            return int(number) if number.is_integer() and "." not in text else number
        if isinstance(current, list):
            values = [float(v) for v in text.replace(" ", "").split(",")]
            if len(values) != len(current):
                raise ValueError
            return values
        return text
    except ValueError:
        kind = ("true or false" if isinstance(current, bool) else
                f"{len(current)} numbers separated by commas" if isinstance(current, list) else "a number")
        raise click.BadParameter(f"{key}={text}: the value must be {kind}") from None


def _set(document: dict, assignment: str) -> None:
    if "=" not in assignment:
        raise click.BadParameter(f"'{assignment}' is not KEY=VALUE, e.g. tolerance_mm.arm=30")
    key, text = (part.strip() for part in assignment.split("=", 1))
    *tables, name = key.split(".")
    node = document
    for table in tables:
        node = node.get(table)
        if not isinstance(node, dict):
            break
    if not isinstance(node, dict) or name not in node or isinstance(node[name], dict):
        raise click.BadParameter(f"no parameter '{key}': `irmocap config show FILE` lists them all")
    node[name] = _parse_value(key, text, node[name])


@config.command(name="set")
@click.argument("mocap", type=click.Path(path_type=Path))
@click.argument("assignments", nargs=-1, required=True)
@friendly_errors
def set_(mocap: Path, assignments: tuple[str, ...]) -> None:
    """Change parameters: KEY=VALUE with the keys `show` lists (lists as comma-separated numbers).

    The values are checked before the file is written (atomically); a bad value changes nothing.

    \b
    Example:
      irmocap config set actor.mocap tolerance_mm.arm=30 distances_mm.left.elbow_wrist=245
    """
    _load(mocap)  # a clear error for a missing or malformed file first
    document = tomllib.loads(mocap.read_text())
    for assignment in assignments:
        _set(document, assignment)
    # The engine checks the whole configuration (ranges, models) when it reads it.
    fd, temporary = tempfile.mkstemp(suffix=".mocap", dir=mocap.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            tomli_w.dump(document, f)
        updated = _core.MocapConfig.load(temporary)
    except (_core.FileError, ValueError) as error:
        raise click.ClickException(f"{str(error).replace(temporary, str(mocap))}; {mocap} is unchanged") from None
    finally:
        os.unlink(temporary)
    problem = updated.validate()
    if problem:
        raise click.ClickException(f"{problem}; {mocap} is unchanged")
    updated.save(mocap)
    for assignment in assignments:
        console.print(f"{assignment.split('=', 1)[0].strip()} = {assignment.split('=', 1)[1].strip()}")


@config.command()
@click.argument("mocap", type=click.Path(path_type=Path))
@click.option("--yes", "-y", is_flag=True, help="Do not ask for confirmation.")
@click.option("--actor", default=None, help="Actor name for the new file (default: the file's, or 'default').")
@friendly_errors
def reset(mocap: Path, yes: bool, actor: str | None) -> None:
    """Reset every parameter to its default (asks first; a new file is created without asking).

    \b
    Example:
      irmocap config reset actor.mocap --yes
    """
    name = actor
    if mocap.exists():
        current = _core.MocapConfig.load(mocap)
        name = name or current.actor
        if not yes and not click.confirm(f"Reset every parameter of {mocap} to its default?", default=False):
            console.print("nothing changed")
            return
    defaults = _core.MocapConfig()
    if name:
        defaults.actor = name
    defaults.save(mocap)
    console.print(f"{mocap}: every parameter at its default (actor {json.dumps(defaults.actor)})")
