"""``irmocap config show|set|reset``: the actor's ``.mocap`` file (SYSTEM.md §6), as the thesis'
MoCap window edits it: "view all parameters", change one, or go back to the defaults."""

from __future__ import annotations

import json
import os
import shutil
import sys
import tempfile
import textwrap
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
    click.echo(parameter_table(_load(mocap), _output_width()))


def _output_width() -> int | None:
    """The terminal's width (COLUMNS when set); None when the listing goes to a file or a pipe."""
    if "COLUMNS" in os.environ or sys.stdout.isatty():
        return shutil.get_terminal_size().columns
    return None


def _value_text(value, unit: str) -> str:
    def number(v) -> str:
        return str(int(v)) if isinstance(v, float) and v.is_integer() else repr(v)

    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, (int, float)):
        text = number(value)
    elif isinstance(value, str):
        text = json.dumps(value)
    else:
        text = "[" + ", ".join(number(v) for v in value) + "]"
    return f"{text} {unit}" if unit else text


# Below this many characters for the meaning column, the meaning goes on the line under its parameter.
MIN_MEANING_COLUMN = 24


def parameter_table(config: _core.MocapConfig, width: int | None) -> str:
    """Every parameter as NAME  VALUE UNIT  MEANING in columns as wide as their widest entry, two
    spaces apart, so a name never runs into its value. Fitted to `width` characters (None: one
    line per parameter): the meaning wraps in its column, or, on a narrow terminal, goes under the
    name, and the value too when even the two columns do not fit."""
    rows = [(p["name"], _value_text(config.get(p["name"]), p["unit"]), p["meaning"])
            for p in _core.MocapConfig.parameters() if p["name"] != "actor"]
    rows += [(f"limb_model.{m.joint}", json.dumps(m.model), "rigid model giving this joint") for m in config.limb_models]
    name_width = max(len(name) for name, _, _ in rows) + 2
    value_width = max(len(value) for _, value, _ in rows) + 2
    meaning_column = 2 + name_width + value_width
    title = f"MoCap configuration for actor {json.dumps(config.actor)}"
    lines = textwrap.wrap(title, max(width, 20), break_long_words=False) if width else [title]
    for name, value, meaning in rows:
        if width is None:
            lines.append(f"  {name:<{name_width}}{value:<{value_width}}{meaning}")
        elif width - meaning_column >= MIN_MEANING_COLUMN:
            wrapped = textwrap.wrap(meaning, width - meaning_column, break_long_words=False) or [""]
            lines.append(f"  {name:<{name_width}}{value:<{value_width}}{wrapped[0]}")
            lines += [" " * meaning_column + more for more in wrapped[1:]]
        else:
            under = "      "
            if 2 + name_width + len(value) <= width:
                lines.append(f"  {name:<{name_width}}{value}")
            elif 2 + len(name) + 2 + len(value) <= width:
                lines.append(f"  {name}  {value}")
            else:
                lines += [f"  {name}", under + value]
            lines += textwrap.wrap(meaning, max(width, len(under) + 12), initial_indent=under, subsequent_indent=under,
                                   break_long_words=False)
    return "\n".join(line.rstrip() for line in lines)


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
