"""``irmocap serve``: stream a session live to other software (issue 5's servers): VRPN (Unreal
LiveLink, Unity, ROS vrpn_mocap), NatNet (OptiTrack clients), VMC (avatar applications) and LSL
(lab recorders). Everything binds to loopback unless --host names another interface."""

from __future__ import annotations

import time
from pathlib import Path

import click

from .. import _core
from .common import console, exit_interrupted, friendly_errors, open_session, realtime_options, session_options, table
from .quality import QualityTally, min_complete_option, require_skeleton_for_min_complete
from .stream_status import StreamStatus


def parse_endpoint(text: str) -> tuple[str, int]:
    host, _, port = text.rpartition(":")
    try:
        number = int(port)
        if not 0 < number < 65536:
            raise ValueError
    except ValueError:
        raise click.BadParameter(f"'{text}' is not HOST:PORT (port 1-65535), e.g. 127.0.0.1:39539",
                                 param_hint="--vmc") from None
    return host or "127.0.0.1", number


@click.command()
@session_options
@click.option("--vrpn", "vrpn_port", type=click.IntRange(1, 65535), default=None,
              help="Serve VRPN trackers on this TCP/UDP port (VRPN's default is 3883).")
@click.option("--vrpn-call-back", type=click.Choice(["loopback", "any", "none"]), default="loopback",
              show_default=True,
              help="Whom a VRPN client's UDP connection request may make the server connect back to: clients on "
                   "this machine (a forged request cannot point it elsewhere), any sender (a network that is yours), "
                   "or none (clients connect with tcp://host:port).")
@click.option("--natnet", is_flag=True, help="Serve NatNet 4.1 (command port 1510, data port 1511).")
@click.option("--natnet-unicast", is_flag=True, help="NatNet to each connected client instead of multicast.")
@click.option("--vmc", "vmc_target", default=None, help="Send VMC (OSC) to this HOST:PORT (e.g. 127.0.0.1:39539).")
@click.option("--lsl", is_flag=True, help="Open Lab Streaming Layer outlets (markers, models, skeleton).")
@click.option("--host", default="127.0.0.1", show_default=True,
              help="Interface the servers bind to: loopback unless you name another one (or 0.0.0.0).")
@click.option("--loop", is_flag=True, help="Replay the session again and again until stopped (Ctrl-C).")
@click.option("--seconds", type=click.FloatRange(min=0.1), default=None, help="Stop after this long.")
@click.option("--speed", default=1.0, show_default=True, type=click.FloatRange(min=0.01, max=100.0),
              help="Replay speed factor (the stream is paced at the recorded rate times this).")
@min_complete_option
@realtime_options
@friendly_errors
def serve(session: Path, models: Path | None, mocap: Path | None, rig: Path | None, actors: tuple, vrpn_port: int | None,
          vrpn_call_back: str, natnet: bool, natnet_unicast: bool, vmc_target: str | None, lsl: bool, host: str, loop: bool, seconds: float | None,
          speed: float, min_complete_pct: float | None, realtime_priority: int | None, lock_memory: bool) -> None:
    """Replay SESSION at its recorded rate and stream every frame to the chosen outputs.

    The summary says how often each model was found and the skeleton fitted and complete in the
    frames streamed, and warns when that is low. Ctrl-C stops with the summary, exit code 130.

    Several actors (--actor NAME=models.toml,actor.mocap, repeated; --models beside them are the
    props): every output carries every actor's skeleton and every model, the actors' named
    NAME:model. NatNet: one skeleton per actor (ids after the rigid bodies'); VRPN: a tracker per
    actor (its joints as sensors) and per model or prop; VMC: one avatar per actor, actor k (in
    --actor order, from 0) to PORT + k of --vmc HOST:PORT; LSL: a stream "irmocap skeleton NAME"
    per actor.

    \b
    Example:
      irmocap serve takes/walk --models models.toml --mocap actor.mocap --vrpn 3883 --natnet --loop
      irmocap serve takes/duet --actor ann=ann.toml,ann.mocap --actor bob=bob.toml,bob.mocap \\
        --models props.toml --natnet --vmc 127.0.0.1:39539
    """
    if not (vrpn_port or natnet or natnet_unicast or vmc_target or lsl):
        raise click.UsageError("choose at least one output: --vrpn PORT, --natnet, --vmc HOST:PORT or --lsl")
    if models is None and not actors:
        raise click.UsageError("streams carry models and the skeleton: give --models (and --mocap for the skeleton), "
                               "or --actor for each actor")
    if models is not None and not models.is_file():
        raise click.ClickException(f"--models {models} does not exist")
    require_skeleton_for_min_complete(min_complete_pct, mocap or (actors[0][2] if actors else None))
    realtime = dict(realtime_priority=realtime_priority or 0, lock_memory=lock_memory)
    # The first replay's session names what the streams describe (its models, one skeleton per actor).
    first = open_session(session, models, mocap, rig, actors, paced=True, speed=speed, **realtime)
    description = first.stream_description
    vmc_port = parse_endpoint(vmc_target)[1] if vmc_target else 0
    if vmc_port + max(len(description.skeleton_names), 1) - 1 > 65535:
        raise click.BadParameter(f"{len(description.skeleton_names)} actors need {len(description.skeleton_names)} "
                                 f"ports from {vmc_port} (one avatar each): give a lower port", param_hint="--vmc")
    servers = []
    if vrpn_port:
        servers.append(_core.VrpnServer(description, host=host, port=vrpn_port, call_back=vrpn_call_back))
    if natnet or natnet_unicast:
        servers.append(_core.NatNetServer(description, local_ip=host,
                                          multicast_group=None if natnet_unicast else "239.255.42.99"))
    if vmc_target:
        target_host, target_port = parse_endpoint(vmc_target)
        servers.append(_core.VmcServer(description, host=target_host, port=target_port, local_host=host))
    outlet = None
    if lsl:
        from ..lsl import LslOutlet

        outlet = LslOutlet([m.name for m in first.models], actors=list(first.actor_names) or None)
    for server in servers:
        server.start()
    frames, started, interrupted = 0, time.perf_counter(), False
    tally = QualityTally(has_skeleton=mocap is not None or bool(actors))
    status = StreamStatus(servers, outlet)  # the live line on stderr: clients, frames/s, dropped
    try:
        while True:
            s = first if first is not None else open_session(session, models, mocap, rig, actors, paced=True,
                                                             speed=speed, **realtime)
            first = None
            with s:
                s.add_module(_core.StreamModule(servers))
                if frames == 0:
                    outputs = [server.name for server in servers] + (["lsl"] if outlet else [])
                    console.print(f"streaming {session} to {', '.join(outputs)} on {host} (Ctrl-C stops)")
                    status.start()
                for fc in s:  # every frame: a replay waits for its iterator
                    if outlet is not None:
                        outlet(fc)
                    tally.add_frame(fc)
                    frames += 1
                    status.frames = frames
                    if seconds is not None and time.perf_counter() - started >= seconds:
                        break
            if not loop or (seconds is not None and time.perf_counter() - started >= seconds):
                break
    except KeyboardInterrupt:
        interrupted = True
    finally:
        status.stop()
        for server in servers:
            server.stop()
    summary = table(f"served {frames} frames in {time.perf_counter() - started:.1f} s", ["Output", "frames sent",
                                                                                         "dropped"])
    for server in servers:
        stats = server.stats
        summary.add_row(server.name, str(stats.get("sent", 0)), str(stats.get("dropped", 0)))
    console.print(summary)
    quality = table("quality of the frames streamed", ["Quantity", "value"])
    tally.add_rows(quality)
    console.print(quality)
    if interrupted:
        tally.report()
        exit_interrupted(f"after streaming {frames} frames (serve writes no file)")
    tally.report(min_complete_pct, "the frames were streamed")
