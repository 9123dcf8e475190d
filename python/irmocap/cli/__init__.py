"""The ``irmocap`` command line (click). Subcommands live one per module; each one's ``--help``
explains every option with an example. Errors are one sentence with what to do, exit code 1."""

from __future__ import annotations

import click

from .. import __version__
from .calibrate import calibrate
from .cameras import cameras


@click.group(context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
@click.version_option(__version__, prog_name="irmocap")
def main() -> None:
    """irmocap: real-time marker-based optical motion capture.

    \b
    Example:
      irmocap calibrate wand recordings/wand --wand-mm 500 --out studio/rig.toml
      irmocap cameras
    """


main.add_command(calibrate)
main.add_command(cameras)

__all__ = ["main"]
