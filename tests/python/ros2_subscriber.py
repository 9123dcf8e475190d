"""A subscriber written with the Python `cyclonedds` package (PyPI; its own DDS implementation, not
irmocap's) that declares the ROS 2 types as ROS 2 maps them to DDS and reads irmocap's results
topics. Run by test_dds_results.py in its own process:

    python ros2_subscriber.py DOMAIN SECONDS   -> prints one JSON object: {topic: [message, ...]}

It prints "ready" first, once its readers exist; it stops after SECONDS without a new message."""


import json
import sys
import time
from dataclasses import dataclass

from cyclonedds.core import Qos, Policy
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.annotations import extensibility
from cyclonedds.idl.types import float64, int32, sequence, uint32
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration


@extensibility("final")
@dataclass
class Time_(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32
    nanosec: uint32


@extensibility("final")
@dataclass
class Header_(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time_
    frame_id: str


@extensibility("final")
@dataclass
class Point_(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64
    y: float64
    z: float64


@extensibility("final")
@dataclass
class Quaternion_(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64
    y: float64
    z: float64
    w: float64


@extensibility("final")
@dataclass
class Pose_(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point_
    orientation: Quaternion_


@extensibility("final")
@dataclass
class PoseArray_(IdlStruct, typename="geometry_msgs::msg::dds_::PoseArray_"):
    header: Header_
    poses: sequence[Pose_]


@extensibility("final")
@dataclass
class Vector3_(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64
    y: float64
    z: float64


@extensibility("final")
@dataclass
class Transform_(IdlStruct, typename="geometry_msgs::msg::dds_::Transform_"):
    translation: Vector3_
    rotation: Quaternion_


@extensibility("final")
@dataclass
class TransformStamped_(IdlStruct, typename="geometry_msgs::msg::dds_::TransformStamped_"):
    header: Header_
    child_frame_id: str
    transform: Transform_


@extensibility("final")
@dataclass
class TFMessage_(IdlStruct, typename="tf2_msgs::msg::dds_::TFMessage_"):
    transforms: sequence[TransformStamped_]


def pose_array(message: PoseArray_) -> dict:
    return {"stamp": [message.header.stamp.sec, message.header.stamp.nanosec], "frame_id": message.header.frame_id,
            "positions": [[p.position.x, p.position.y, p.position.z] for p in message.poses],
            "orientations": [[p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w]
                             for p in message.poses]}


def tf_message(message: TFMessage_) -> dict:
    return {"transforms": [{"stamp": [t.header.stamp.sec, t.header.stamp.nanosec], "frame_id": t.header.frame_id,
                            "child": t.child_frame_id,
                            "translation": [t.transform.translation.x, t.transform.translation.y,
                                            t.transform.translation.z],
                            "rotation": [t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z,
                                         t.transform.rotation.w]} for t in message.transforms]}


def main() -> None:
    domain, quiet_s = int(sys.argv[1]), float(sys.argv[2])
    participant = DomainParticipant(domain)
    # Transient-local: the frames irmocap wrote before this reader had matched its writer still come.
    qos = Qos(Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100)), Policy.History.KeepLast(1000),
              Policy.Durability.TransientLocal)
    readers = {
        "rt/irmocap/markers": (DataReader(participant, Topic(participant, "rt/irmocap/markers", PoseArray_), qos=qos),
                               pose_array),
        "rt/irmocap/skeleton": (DataReader(participant, Topic(participant, "rt/irmocap/skeleton", PoseArray_),
                                           qos=qos), pose_array),
        "rt/tf": (DataReader(participant, Topic(participant, "rt/tf", TFMessage_), qos=qos), tf_message),
    }
    print("ready", flush=True)
    received = {name: [] for name in readers}
    last = time.monotonic()
    started = False
    while time.monotonic() - last < (quiet_s if started else 60.0):
        got = False
        for name, (reader, convert) in readers.items():
            for message in reader.take(N=100):
                received[name].append(convert(message))
                got = True
        if got:
            last = time.monotonic()
            started = True
        time.sleep(0.005)
    print(json.dumps(received), flush=True)


if __name__ == "__main__":
    main()
