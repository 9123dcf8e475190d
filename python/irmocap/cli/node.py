"""``irmocap node``: a camera node -- capture and detection on the camera's host, the blobs published on
DDS for the solver (``Session(source="dds:domain=N?cameras=...")``, or ``irmocap replay|serve|ui dds:...``)."""

from __future__ import annotations

import signal
from pathlib import Path

import click

from .. import _core
from .common import console, friendly_errors, realtime_options, refuse_overwrite, table


@click.command()
@click.option("--source", required=True,
              help="The cameras on this host: aravis:cam0=<id>,..., v4l2:/dev/video0, replay:<session folder> or "
                   "synthetic[:cameras=2,...] (the simulator). replay:<folder>?preload_mb=N decodes the whole take "
                   "into memory first (at most N MB, else refused), so that per frame the node does what a camera "
                   "host does: detection and publishing, no image decoding.")
@click.option("--rig", "rig", required=True, type=click.Path(exists=True, dir_okay=False, path_type=Path),
              help="rig.toml with these cameras' intrinsics and masks (the solver's rig).")
@click.option("--domain", type=click.IntRange(0, 232), required=True,
              help="The DDS domain id the solver subscribes on (dds:domain=N). Keep it private to your studio.")
@click.option("--cameras", default="",
              help="Publish only these of the source's cameras (comma separated names); default: all of them.")
@click.option("--paced", is_flag=True, help="Replay and simulator: deliver at the recorded rate (as a camera would).")
@click.option("--wait-s", type=click.FloatRange(0.0), default=0.0, show_default=True,
              help="Before starting the cameras, wait this long for the solver to subscribe (0: start at once).")
@click.option("--frames", type=click.IntRange(0), default=0, help="Stop after this many frame sets (0: until the end).")
@click.option("--clock-start-ns", type=click.IntRange(0), default=0,
              help="Simulated cameras in several nodes on one machine, as if on one trigger: the steady clock time "
                   "(time.monotonic_ns()) of the take's first frame. Frame k goes out k periods later; a node started "
                   "late begins at the current frame. Replay and synthetic sources only.")
@click.option("--max-image-hz", type=click.FloatRange(0.0, 1000.0), default=5.0, show_default=True,
              help="Camera images on request (the studio, masks: dds:...&images=N): at most this many a second of a "
                   "camera, whatever is asked (0: never send images).")
@click.option("--record", "record", type=click.Path(path_type=Path), default=None,
              help="Also record this node's cameras' images into this session folder (lossless, on this host: nodes "
                   "send no pixels); it replays to the same blobs (irmocap replay FOLDER).")
@click.option("--record-format", type=click.Choice(["png", "ffv1"]), default="png", show_default=True,
              help="png: one 8-bit grey PNG per camera and frame; ffv1: one lossless FFV1 video per camera.")
@click.option("--overwrite", is_flag=True, help="Replace the --record folder if it exists.")
@realtime_options
@friendly_errors
def node(source: str, rig: Path, domain: int, cameras: str, paced: bool, wait_s: float, frames: int,
         clock_start_ns: int, max_image_hz: float, record: Path | None, record_format: str, overwrite: bool,
         realtime_priority: int | None, lock_memory: bool) -> None:
    """Run a camera node: detect each camera's blobs here and publish them on DDS, per frame set, with their
    detector columns (area, roundness, merged, flux), mid-exposure times, frame ids and health.

    \b
    Examples (one node per camera host, one solver):
      irmocap node --source aravis:cam0=CAM1,cam1=CAM2 --rig rig.toml --domain 17
      irmocap node --source replay:takes/walk --cameras cam2,cam3 --rig rig.toml --domain 17 --paced
      irmocap node --source aravis:cam0=CAM1 --rig rig.toml --domain 17 --record takes/walk-cam0
      python -c "import irmocap; s = irmocap.Session(source='dds:domain=17?cameras=cam0,cam1,cam2,cam3', rig='rig.toml')"
    Cyclone DDS picks the network from CYCLONEDDS_URI (e.g. a studio's camera network interface).
    """
    if paced and clock_start_ns:
        raise click.BadParameter("--paced and --clock-start-ns both pace the frames: give one",
                                 param_hint="--clock-start-ns")
    if record is not None:
        refuse_overwrite(record, overwrite, "--record")
    features = _core.build_features()
    if not features["dds"]["enabled"]:
        raise click.ClickException("this irmocap was built without Cyclone DDS: install cyclonedds-dev and "
                                   "cyclonedds-tools (scripts/install_deps.sh) and rebuild to run camera nodes")
    names = [c.strip() for c in cameras.split(",") if c.strip()]
    stopping = {"now": False}

    def stop(*_args) -> None:
        stopping["now"] = True

    previous = signal.signal(signal.SIGTERM, stop)
    try:
        try:
            stats = _core.run_camera_node(source, str(rig), domain, names, paced=paced, wait_for_solver_s=wait_s,
                                          max_frames=frames, clock_start_ns=clock_start_ns,
                                          keep_going=lambda: not stopping["now"], max_image_hz=max_image_hz,
                                          record=str(record) if record is not None else "",
                                          record_format=record_format, overwrite=overwrite,
                                          realtime_priority=realtime_priority or 0, lock_memory=lock_memory)
        except KeyboardInterrupt:
            console.print("[yellow]node stopped (Ctrl-C)")
            return
        except RuntimeError as error:
            raise click.ClickException(str(error)) from None
    finally:
        signal.signal(signal.SIGTERM, previous)
    if not stats["solver_found"]:
        raise click.ClickException(f"no solver subscribed on DDS domain {domain} within {wait_s:g} s: start it "
                                   f"(Session(source='dds:domain={domain}?cameras=...')) or check CYCLONEDDS_URI")
    t = table(f"camera node {stats['node']} on DDS domain {domain}", ["Quantity", "value"])
    t.add_row("frame sets published", str(stats["sets"]))
    t.add_row("camera frames published", str(stats["samples"]))
    t.add_row("blobs per camera frame (mean)", f"{stats['blobs'] / max(stats['samples'], 1):.1f}")
    t.add_row("bytes per camera frame (mean, payload)", f"{stats['bytes'] / max(stats['samples'], 1):.0f}")
    t.add_row("detection ms per set (mean)", f"{1e3 * stats['detect_s'] / max(stats['sets'], 1):.3f}")
    t.add_row("camera images sent on request", str(stats["images"]))
    t.add_row("frame sets the source dropped", str(stats["source_dropped"]))
    recording = stats.get("recording")
    if recording is not None:
        t.add_row("frames recorded", f"{recording['written']} in {recording['folder']}")
        t.add_row("frames not recorded (writers behind, source lost)",
                  str(recording["dropped"] + recording["source_lost"]))
    console.print(t)
    if recording is not None and recording["error"]:
        raise click.ClickException(f"the recording stopped early: {recording['error']} ({recording['written']} frames "
                                   f"are in {recording['folder']})")
