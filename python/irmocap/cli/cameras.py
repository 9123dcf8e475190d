"""``irmocap cameras``: the live cameras irmocap can open on this machine, with the id to put into
a source spec. One lister per backend in ``CAMERA_LISTERS``; a new backend (V4L2) adds its own."""

from __future__ import annotations

import json
from typing import Callable

import click

from .. import _core
from .common import console, friendly_errors, table

# Exit code when no camera is found (1 is an error, 2 a usage error).
EXIT_NO_CAMERAS = 3

# backend name -> (lister returning CameraDeviceInfo-like objects, how a source spec names them)
CAMERA_LISTERS: dict[str, tuple[Callable[[], list], str]] = {
    "aravis": (_core.list_aravis_cameras, "aravis:{ids}"),
}

NO_CAMERAS_HINT = (
    "no cameras found. GigE Vision cameras need power and an address on this computer's subnet (and a "
    "firewall that lets GigE Vision discovery answers in, UDP port 3956); USB3 Vision cameras need read/write "
    "access to their USB device (a udev rule); then run `irmocap cameras` again."
)


def _row(info) -> dict:
    return {name: getattr(info, name) for name in
            ("backend", "source_id", "vendor", "model", "serial", "address", "protocol", "device_id")}


@click.command()
@click.option("--backend", "backends", multiple=True, type=click.Choice(sorted(CAMERA_LISTERS)),
              help="Only this backend (repeat for several); default: all.")
@click.option("--json", "as_json", is_flag=True, help="Print a JSON list instead of a table.")
@click.option("--fake", is_flag=True, hidden=True, help="Include Aravis' in-process fake camera (tests, demos).")
@friendly_errors
def cameras(backends: tuple[str, ...], as_json: bool, fake: bool) -> None:
    """List the live cameras irmocap can open, with the id a session's source takes.

    GigE Vision and USB3 Vision cameras are found through Aravis (GigE discovery waits about 1 s
    for answers). The ID column goes into the source spec, cameras named as in the rig:

    \b
    Example:
      irmocap cameras
      python -c "import irmocap; irmocap.Session(source='aravis:cam0=CAM1,cam1=CAM2', rig='rig.toml')"

    Exits with code 3 when no camera is found.
    """
    if not _core.build_features()["aravis"]["enabled"]:
        raise click.ClickException("this irmocap was built without Aravis (IRMOCAP_WITH_ARAVIS=OFF or libaravis-dev "
                                   "missing), so it lists no GigE Vision / USB3 Vision cameras: install libaravis-dev "
                                   "and rebuild")
    if fake:
        _core.enable_aravis_fake_interface()
    rows = []
    for backend in backends or sorted(CAMERA_LISTERS):
        lister, _ = CAMERA_LISTERS[backend]
        rows.extend(_row(info) for info in lister())
    if as_json:
        click.echo(json.dumps(rows, indent=2))
    elif rows:
        t = table("Cameras", ["Backend", "ID", "Vendor", "Model", "Serial", "Address", "Protocol"])
        for r in rows:
            t.add_row(r["backend"], r["source_id"], r["vendor"], r["model"], r["serial"], r["address"], r["protocol"])
        console.print(t)
        by_backend: dict[str, list[str]] = {}
        for r in rows:
            by_backend.setdefault(r["backend"], []).append(r["source_id"])
        for backend, ids in by_backend.items():
            console.print(f"source spec: {CAMERA_LISTERS[backend][1].format(ids=','.join(ids))}")
    if not rows:
        click.echo(f"irmocap cameras: {NO_CAMERAS_HINT}", err=True)
        raise SystemExit(EXIT_NO_CAMERAS)
