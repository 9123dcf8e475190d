"""The ``irmocap`` command line (click). Subcommands live one per module; each one's ``--help``
explains every option with an example. Errors are one sentence with what to do, exit code 1."""

from __future__ import annotations

import click

from .. import __version__, build_features
from .batch import batch
from .calibrate import calibrate
from .cameras import cameras
from .config import config
from .demo import demo
from .export import export
from .label import label
from .mask import mask
from .node import node
from .record import record
from .replay import replay
from .serve import serve
from .teach import teach
from .ui import ui


def version_message() -> str:
    """`irmocap --version`: the version and the optional engines this build has (IRMOCAP_WITH_<NAME>)."""
    lines = [f"irmocap {__version__}"]
    for name, feature in build_features().items():
        lines.append(f"  {name}: {'yes' if feature['enabled'] else 'no'} - {feature['description']}")
    return "\n".join(lines)


@click.group(context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
@click.version_option(__version__, prog_name="irmocap", message=version_message())
def main() -> None:
    """irmocap: real-time marker-based optical motion capture.

    \b
    Example, the walk-through on built-in sample takes (README.md has it all; your own takes work alike):
      irmocap demo --session /tmp/walk
      irmocap replay /tmp/walk
      irmocap demo --wand --session /tmp/calibration
      irmocap calibrate wand /tmp/calibration/wand --wand-mm 500 --out /tmp/calibration/rig.toml
      irmocap calibrate floor /tmp/calibration/lframe --rig /tmp/calibration/rig.toml --marker-height-mm 7
      irmocap mask /tmp/calibration/empty --rig /tmp/calibration/rig.toml --out /tmp/calibration/rig.toml --overwrite
      irmocap demo --tpose --session /tmp/tpose
      irmocap teach /tmp/tpose --models /tmp/me/models.toml --mocap /tmp/me/me.mocap
      irmocap demo --actor --session /tmp/actor
      irmocap export /tmp/actor --models /tmp/me/models.toml --mocap /tmp/me/me.mocap --out /tmp/walk.bvh --out /tmp/walk.c3d
    \b
    With cameras: irmocap cameras, then
      irmocap record --source v4l2:/dev/video0,/dev/video2 --out recordings/wand --seconds 30
    \b
    Many takes at once, on Dask: irmocap batch label trials/*.c3d --models M --mocap C --out labelled
    """


for command in (demo, cameras, record, replay, calibrate, mask, teach, label, export, batch, serve, config, ui, node):
    main.add_command(command)

__all__ = ["main"]
