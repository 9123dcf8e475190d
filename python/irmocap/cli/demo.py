"""``irmocap demo``: the built-in sample session end to end (what `scripts/demo.sh` runs)."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from .. import demo as demo_session
from .common import friendly_errors


@click.command()
@click.option("--cameras", default=None, type=click.IntRange(2, 8),
              help="Cameras of the sample rig: 2 (the thesis' pair) unless given; 4 in a ring with --wand.")
@click.option("--every", default=10, show_default=True, type=click.IntRange(min=1), help="Print every Nth frame.")
@click.option("--session", type=click.Path(path_type=Path), default=None,
              help="Keep the rendered sample session in this folder (rendered once, replayed afterwards).")
@click.option("--actor", is_flag=True,
              help="Instead: the simulated actor in the thesis' suit (cap, vest, limb bands) walking, with its "
                   "models.toml and actor.mocap written beside the take, replayed with the skeleton.")
@click.option("--wand", is_flag=True,
              help="Instead: render the calibration takes into --session (a wand wave, an L-frame, an empty volume, "
                   "each with a rig measured by hand) for `irmocap calibrate wand|floor|check` and `irmocap mask`.")
@click.option("--tpose", is_flag=True,
              help="Instead: render a T-pose of the actor in the thesis' suit into --session, for `irmocap teach`.")
@friendly_errors
def demo(cameras: int | None, every: int, session: Path | None, actor: bool, wand: bool, tpose: bool) -> None:
    """Render the built-in sample session (a real Vicon walking trial seen by simulated cameras) and
    replay it through the pipeline, printing 3D markers, their error against the truth and timings.
    With --actor, an actor in the thesis' suit and the skeleton: ready for `irmocap ui` and a BVH.

    \b
    Example:
      irmocap demo --session /tmp/walk
      irmocap replay /tmp/walk
      irmocap demo --actor --session /tmp/actor
      irmocap export /tmp/actor --models /tmp/actor/models.toml --mocap /tmp/actor/actor.mocap --out walk.bvh
      irmocap demo --wand --session /tmp/calibration
      irmocap demo --tpose --session /tmp/tpose
    """
    if actor + wand + tpose > 1:
        raise click.UsageError("choose one of --actor, --wand and --tpose")
    if (wand or tpose) and session is None:
        raise click.UsageError(f"--{'wand' if wand else 'tpose'} renders takes to keep: give --session FOLDER")
    if wand:
        demo_session.render_calibration(session, cameras=cameras or 4)
        return
    if tpose:
        demo_session.render_tpose(session)
        return
    status = demo_session.run(cameras or 2, every, session, out=sys.stdout, actor=actor)
    if status != 0:
        raise click.ClickException("the demo replayed no frame or fitted no complete skeleton (see above)")
