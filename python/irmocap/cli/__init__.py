"""The ``irmocap`` command line (click). Subcommands live one per module; each one's ``--help``
explains every option with an example. Errors are one sentence with what to do, exit code 1."""

from __future__ import annotations

import click

from .. import __version__
from .calibrate import calibrate
from .cameras import cameras
from .config import config
from .demo import demo
from .export import export
from .label import label
from .mask import mask
from .record import record
from .replay import replay
from .serve import serve
from .teach import teach
from .ui import ui


@click.group(context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
@click.version_option(__version__, prog_name="irmocap")
def main() -> None:
    """irmocap: real-time marker-based optical motion capture.

    \b
    Example, from the sample session to a BVH:
      irmocap demo --session /tmp/walk
      irmocap replay /tmp/walk
      irmocap calibrate wand recordings/wand --wand-mm 500 --out studio/rig.toml
      irmocap mask recordings/empty --rig studio/rig.toml --out studio/rig.toml --overwrite
      irmocap cameras
      irmocap record --source v4l2:/dev/video0,/dev/video2 --out recordings/wand --seconds 30
      irmocap teach takes/tpose --models actor/models.toml --mocap actor/actor.mocap
      irmocap export takes/walk --models actor/models.toml --mocap actor/actor.mocap --out walk.bvh
    """


for command in (demo, cameras, record, replay, calibrate, mask, teach, label, export, serve, config, ui):
    main.add_command(command)

__all__ = ["main"]
