"""``irmocap ui``: the studio, a local web UI on a replayed session (SYSTEM.md §8)."""

from __future__ import annotations

import asyncio
import signal
import webbrowser
from pathlib import Path

import click

from .common import console, friendly_errors, parse_actor_options


@click.command()
@click.argument("source", metavar="SOURCE")
@click.option("--models", type=click.Path(path_type=Path), help="models.toml: the rigid models to track.")
@click.option("--mocap", type=click.Path(path_type=Path),
              help="The actor (.mocap): with --models the skeleton is fitted and the MoCap panel tunes it live.")
@click.option("--actor", "actors", multiple=True, metavar="NAME=MODELS,MOCAP", callback=parse_actor_options,
              help="One of several actors: NAME=models.toml,actor.mocap (repeat for each; instead of --models and "
                   "--mocap). The 3D view draws every actor in its colour with its name; the MoCap panel tunes "
                   "the actor chosen in its selector.")
@click.option("--rig", type=click.Path(path_type=Path), help="rig.toml (default: the session's own rig).")
@click.option("--host", default="127.0.0.1", show_default=True,
              help="Address to listen on. Another than loopback needs --allow-remote.")
@click.option("--allow-remote", is_flag=True,
              help="Serve on a non-loopback --host: anyone on the network with the printed URL (its token) "
                   "controls the session and its files. Only on a network that is yours.")
@click.option("--workdir", type=click.Path(path_type=Path, file_okay=False),
              help="The folder the page may load from and write into (configs, recordings, rigs); "
                   "default: the replayed session's folder, or the current folder for a live source.")
@click.option("--exports", "exports_dir", type=click.Path(path_type=Path, file_okay=False),
              help="The folder the RAW exports go to (created by the first export; an existing file is never "
                   "replaced: a new numbered name); default: exports/ in the replayed session's folder, or in "
                   "--workdir (the current folder) for a live source.")
@click.option("--port", default=8080, show_default=True, type=click.IntRange(0, 65535),
              help="TCP port (0: any free port).")
@click.option("--speed", default=1.0, show_default=True, type=click.FloatRange(min=0.01),
              help="Replay speed (x the recorded rate).")
@click.option("--unpaced", is_flag=True, help="Replay as fast as the pipeline runs instead of at the recorded rate.")
@click.option("--no-loop", is_flag=True, help="Stop at the end of the replay instead of starting again.")
@click.option("--max-hz", default=30.0, show_default=True, type=click.FloatRange(1.0, 120.0),
              help="Most frames a second the UI samples and sends to each browser.")
@click.option("--image-width", default=320, show_default=True, type=click.IntRange(64, 4096),
              help="Camera images are sent at most this wide (downscaled, bright blobs kept).")
@click.option("--image-format", type=click.Choice(["jpg", "png"]), default="jpg", show_default=True,
              help="Camera images as JPEG (small) or PNG (the exact pixels).")
@click.option("--open", "open_browser", is_flag=True, help="Open the page in the default browser.")
@friendly_errors
def ui(source: str, models: Path | None, mocap: Path | None, actors: tuple, rig: Path | None, host: str,
       allow_remote: bool,
       workdir: Path | None, exports_dir: Path | None, port: int, speed: float, unpaced: bool, no_loop: bool, max_hz: float, image_width: int,
       image_format: str, open_browser: bool) -> None:
    """The studio: what the cameras see, what the engine made of it, and the MoCap panel.

    SOURCE is a recorded session folder (or replay:<folder>), or live: synthetic[:cameras=4,...]
    (the simulator), v4l2:/dev/video0,/dev/video2 or aravis:<id>,<id> (cameras), or camera nodes
    (dds:domain=N?cameras=cam0,cam1 with --rig; `irmocap node`: their images come on request, 2 a second
    unless the source says images=N). The page shows
    every camera's image with the blobs, reprojected 3D markers, ghosts, merged blobs, model axes and the
    skeleton drawn over it; a 3D view; the session bar (start/stop, record, play, pause, step, seek,
    speed, frames/s, timings, drops, camera health, events); and the MoCap panel, which changes
    the running fitter live: load, save, reset, all parameters, accuracy, head rotation, marker
    distances, and the RAW export (into --exports). Its calibration wizard collects a wand wave from the running
    session, shows each camera's coverage as you wave, calibrates, sets the floor from an L-frame
    and saves the rig. The pipeline runs at full rate; the UI samples it. Stop with Ctrl+C.

    The page's address carries a secret made for this launch (?token=..., as Jupyter does): only
    who has it can use the studio, and the page may name files only inside --workdir (RAW exports:
    inside --exports).

    \b
    Examples:
      irmocap ui recordings/take1 --models studio/models.toml --mocap studio/actor.mocap
      irmocap ui takes/duet --actor ann=ann/models.toml,ann/actor.mocap --actor bo=bo/models.toml,bo/actor.mocap
      irmocap ui recordings/wand        # the calibration wizard on a recorded wand wave
      # then open the address it prints: http://127.0.0.1:8080/?token=...
      irmocap ui synthetic --port 8081
      irmocap ui "dds:domain=17?cameras=cam0,cam1,cam2,cam3" --rig studio/rig.toml
    """
    from ..ui import SessionRunner, SessionSpec, StudioServer, serve
    from ..ui.access import check_bind_address

    try:
        check_bind_address(host, allow_remote)
    except ValueError as error:
        raise click.UsageError(str(error)) from None
    if workdir is not None and not workdir.is_dir():
        raise click.UsageError(f"--workdir {workdir} is not an existing folder: create it first")
    if actors and (models is not None or mocap is not None):
        raise click.UsageError("give either --actor (each actor's models and .mocap) or --models/--mocap, not both")
    spec = SessionSpec(source=source, rig=rig, models=models, mocap=mocap, actors=actors, paced=not unpaced,
                       speed=speed, loop=not no_loop)
    runner = SessionRunner(spec)
    try:
        server = StudioServer(runner, max_hz=max_hz, max_image_width=image_width, image_format=image_format,
                              workdir=workdir, allow_remote=allow_remote, exports_dir=exports_dir)
    except ValueError:
        runner.close()
        raise

    async def main() -> None:
        try:
            app_runner = await serve(server, host, port)
        except OSError as error:
            raise click.ClickException(f"cannot listen on {host}:{port} ({error.strerror or error}): "
                                       "choose another --port") from None
        bound = app_runner.addresses[0][1]
        shown_host = f"[{host}]" if ":" in host else host
        url = f"http://{shown_host}:{bound}/?token={server.token}"
        who = (f", actors {', '.join(runner.actor_names)}" if actors else ", actor" if runner.has_actor else "")
        console.print(f"irmocap studio ({runner.frame_count} frames, {len(runner.rig)} cameras{who}); open\n  {url}\n"
                      f"files go to {server.workdir}; RAW exports to {server.exports_dir}; Ctrl+C stops",
                      soft_wrap=True)
        runner.start()
        if open_browser:
            webbrowser.open(url)
        stop = asyncio.Event()
        asyncio.get_running_loop().add_signal_handler(signal.SIGTERM, stop.set)  # a service manager's stop
        try:
            await stop.wait()
        finally:
            await app_runner.cleanup()

    try:
        asyncio.run(main())
    except KeyboardInterrupt:
        console.print("stopped")
    finally:
        runner.close()
