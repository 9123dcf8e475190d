"""A hostile camera node written with the Python `cyclonedds` package (its own DDS implementation, not
irmocap's): it declares camera_frames.idl's types itself and writes raw samples, plausible and not.
Run by test_dds_hostile.py in its own process:

    python dds_raw_writer.py DOMAIN CAMERAS FRAMES     (CAMERAS: cam0,cam1)

It waits for the solver's reader, then writes FRAMES camera frames of each camera 10 ms apart, each with
two good blobs (x = 10 + frame, y = 20 and 30) and the implausible ones listed in HOSTILE, frame 1
of the last camera with 5000 good blobs more (past the 4096 a frame the solver takes), one camera image whose size does not
add up, then the end of the stream. It prints one line: the blobs the solver should refuse (all cameras)."""

import sys
import time
from dataclasses import dataclass

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.annotations import extensibility, keylist
from cyclonedds.idl.types import byte, int32, int64, sequence, uint32, uint64
from cyclonedds.pub import DataWriter
from cyclonedds.topic import Topic
from cyclonedds.util import duration


@extensibility("final")
@dataclass
class Blob(IdlStruct, typename="irmocap_dds::Blob"):
    x_px: float
    y_px: float
    area_px: float
    flux: float
    roundness: float
    uncertainty_px: float
    peak: byte  # IDL octet (the XTypes uint8 kind is one Debian's Cyclone DDS 0.10 cannot parse: it crashes)
    merged: bool
    split: bool
    truncated: bool


@extensibility("final")
@dataclass
class CameraHealth(IdlStruct, typename="irmocap_dds::CameraHealth"):
    frames: uint64
    missing_frames: uint64
    source_dropped: uint64
    blobs: uint32


@extensibility("final")
@keylist(["camera"])
@dataclass
class CameraFrame(IdlStruct, typename="irmocap_dds::CameraFrame"):
    camera: str
    node: str
    frame_index: uint64
    device_frame_id: uint64
    timestamp_ns: int64
    captured_host_ns: int64
    sent_host_ns: int64
    valid: bool
    end_of_stream: bool
    width: int32
    height: int32
    health: CameraHealth
    blobs: sequence[Blob]


@extensibility("final")
@keylist(["camera"])
@dataclass
class CameraImage(IdlStruct, typename="irmocap_dds::CameraImage"):
    camera: str
    node: str
    frame_index: uint64
    timestamp_ns: int64
    width: int32
    height: int32
    pixels: sequence[byte]


def blob(x: float, y: float) -> Blob:
    return Blob(x, y, 12.0, 3000.0, 0.95, 0.05, 200, False, False, False)


NAN, INF = float("nan"), float("inf")
# Each frame carries these besides its two good blobs: not finite, or beyond any camera's image.
HOSTILE = [blob(NAN, 5.0), blob(5.0, INF), blob(2.0e5, 5.0), blob(5.0, -3.0e5),
           Blob(50.0, 50.0, NAN, 3000.0, 0.9, 0.05, 200, False, False, False)]
MANY = 5000


def main() -> None:
    domain, cameras, frames = int(sys.argv[1]), sys.argv[2].split(","), int(sys.argv[3])
    participant = DomainParticipant(domain)
    qos = Qos(Policy.Reliability.Reliable(duration(milliseconds=100)), Policy.History.KeepLast(64),
              Policy.Durability.TransientLocal)
    writer = DataWriter(participant, Topic(participant, "irmocap/camera_frames", CameraFrame, qos=qos), qos=qos)
    image_qos = Qos(Policy.Reliability.Reliable(duration(milliseconds=100)), Policy.History.KeepLast(1))
    images = DataWriter(participant, Topic(participant, "irmocap/camera_images", CameraImage, qos=qos), qos=image_qos)
    deadline = time.monotonic() + 20.0
    while writer.get_matched_subscriptions() == [] or images.get_matched_subscriptions() == []:
        if time.monotonic() > deadline:
            sys.exit("no solver subscribed within 20 s")
        time.sleep(0.01)
    time.sleep(0.2)
    health = CameraHealth(0, 0, 0, 0)
    refused = 0
    for f in range(frames):
        t_ns = 1_000_000_000 + f * 10_000_000
        for camera in cameras:
            good = [blob(10.0 + f, 20.0), blob(10.0 + f, 30.0)]
            blobs = good + HOSTILE
            refused += len(HOSTILE)
            if f == 1 and camera == cameras[-1]:  # (one camera: 4096 blobs in two would keep the solver long)
                blobs = blobs + [blob(1.0 + i % 100, 1.0 + i // 100) for i in range(MANY)]
                refused += len(blobs) - 4096  # past the cap, whatever they are
            if f == 2:  # 10 x 10 claimed, 7 pixels sent
                images.write(CameraImage(camera, "hostile", f, t_ns, 10, 10, [1] * 7))
            writer.write(CameraFrame(camera, "hostile", f, 0, t_ns, time.monotonic_ns(), time.monotonic_ns(), True,
                                     False, 160, 120, health, blobs))
        time.sleep(0.01)
    for camera in cameras:
        writer.write(CameraFrame(camera, "hostile", frames, 0, 0, 0, 0, False, True, 160, 120, health, []))
    time.sleep(0.5)  # let the reliable protocol deliver the last samples
    print(refused, flush=True)


if __name__ == "__main__":
    main()
