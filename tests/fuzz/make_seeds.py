"""Writes the seed corpus of the fuzz targets (tests/fuzz/corpus/<target>/seed_*): small valid
inputs made by our own writers, and the malformed inputs issue 16 found, each a regression test.

    .venv/bin/python tests/fuzz/make_seeds.py     # after `pip install .`; seeds are committed

Inputs a fuzzing run finds go into the same folders (scripts/fuzz.sh copies them there).
"""

from __future__ import annotations

import struct
import tempfile
from pathlib import Path

import numpy as np

import irmocap
from irmocap import simulate

CORPUS = Path(__file__).parent / "corpus"


def put(target: str, name: str, data: bytes) -> None:
    folder = CORPUS / target
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"seed_{name}").write_bytes(data)


def c3d_parameter_data_at(data: bytes, name: bytes, group_id: int = 1) -> int:
    at = 512 + 4
    while True:
        nchars, pid = data[at], data[at + 1] - 256 if data[at + 1] > 127 else data[at + 1]
        offset_at = at + 2 + nchars
        if pid == group_id and data[at + 2:offset_at] == name:
            return offset_at + 4 + data[offset_at + 3]
        at = offset_at + int.from_bytes(data[offset_at:offset_at + 2], "little", signed=True)


def png_seeds() -> None:
    """Recorded images (64 x 48, as fuzz_png decodes): ours, one cut in half, one with its deflate
    data scrambled under a valid CRC, and the other formats a PNG can hold (PIL writes them)."""
    import io
    import zlib
    from PIL import Image
    image = (np.arange(64 * 48) % 251).astype(np.uint8).reshape(48, 64)
    ours = irmocap.encode_grey_image(image, ".png")
    put("png", "valid", ours)
    put("png", "truncated", ours[: len(ours) // 2])
    at = 8 + 25
    length = struct.unpack(">I", ours[at:at + 4])[0]
    data = bytes(b ^ 0x5A if i % 7 == 2 else b for i, b in enumerate(ours[at + 8:at + 8 + length]))
    chunk = ours[at:at + 8] + data + struct.pack(">I", zlib.crc32(b"IDAT" + data))
    put("png", "scrambled", ours[:at] + chunk + ours[at + 12 + length:])
    others = {"grey_1bit": Image.fromarray(image > 120), "grey_16bit": Image.fromarray(image.astype(np.uint16) * 200),
              "colour": Image.fromarray(np.dstack([image] * 3)), "palette": Image.fromarray(image).convert("P")}
    for name, picture in others.items():
        out = io.BytesIO()
        picture.save(out, format="PNG")
        put("png", name, out.getvalue())


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        positions = np.arange(2 * 3 * 3, dtype=float).reshape(2, 3, 3) + 100.0
        positions[1, 2] = np.nan
        irmocap.write_c3d(tmp / "a.c3d", ["LASI", "RASI", "M\u00fcller"], positions, 100.0, descriptions=["left", "", "x"])
        good = (tmp / "a.c3d").read_bytes()
        put("c3d", "valid", good)
        for label, name, value, type_code in [("used_float_5e8", b"USED", struct.pack("<f", 5e8), 4),
                                              ("scale_nan", b"SCALE", struct.pack("<f", float("nan")), None),
                                              ("rate_inf", b"RATE", struct.pack("<f", float("inf")), None),
                                              ("data_start_1", b"DATA_START", (1).to_bytes(2, "little"), None)]:
            bad = bytearray(good)
            at = c3d_parameter_data_at(good, name)
            if type_code is not None:
                bad[at - 2] = type_code
            bad[at:at + len(value)] = value
            put("c3d", label, bytes(bad))
        put("c3d", "header_only", good[:1024])

        irmocap.write_trc(tmp / "a.trc", ["A", "B"], positions[:, :2], 100.0)
        put("trc", "valid", (tmp / "a.trc").read_bytes())
        irmocap.write_csm(tmp / "a.csm", ["A", "B"], positions[:, :2], 100.0)
        put("csm", "valid", (tmp / "a.csm").read_bytes())

        actor = irmocap.SyntheticActor()
        put("raw", "count_too_big", b"4000000000\n" + b"1 2 3\n" * 20)
        put("raw", "valid", b"1\n" + b"".join(b"%d 2 3\n" % i for i in range(20)))

        simulate.thesis_rig(2).save(tmp / "rig.toml")
        rig = (tmp / "rig.toml").read_bytes()
        put("rig", "valid", rig)
        put("rig", "width_wraps", rig.replace(b"width = 640", b"width = 4294967936", 1))
        put("rig", "huge", rig.replace(b"width = 640", b"width = 100000").replace(b"height = 480", b"height = 100000"))

        irmocap.save_models(tmp / "models.toml", actor.models())
        put("models", "valid", (tmp / "models.toml").read_bytes())
        actor.config().save(tmp / "actor.mocap")
        mocap = (tmp / "actor.mocap").read_bytes()
        put("mocap", "valid", mocap)
        import re
        put("mocap", "depth_wraps", re.sub(rb"(?m)^depth = -?\d+", b"depth = 2147483648", mocap, count=1))

        markers = np.array([0.0, 0.0, 1000.0]) + np.zeros((3, 2, 3))
        irmocap.render_session(tmp / "session", simulate.thesis_rig(2), markers, 100.0)
        toml = (tmp / "session" / "session.toml").read_bytes()
        csv = (tmp / "session" / "frames.csv").read_bytes()
        put("session", "valid", toml + b"\n%%\n" + csv)
        put("session", "frame_count_huge",
            re.sub(rb"frame_count = \d+", b"frame_count = 1099511627776", toml) + b"\n%%\n" + csv)

    png_seeds()
    put("natnet_request", "connect", b"\x00\x00\x05\x00Ping\x00")
    put("natnet_request", "modeldef", b"\x04\x00\x00\x00")
    put("natnet_request", "bitstream", b"\x02\x00\x0a\x00Bitstream\x00")
    put("natnet_request", "short", b"\x07")
    put("natnet_request", "declares_more", b"\x00\x00\xff\xff")
    cookie = b"vrpn: ver. 07.35  0".ljust(24, b"\x00")
    header = struct.pack(">iiiiii", 24 + 8, 0, 0, 0, -1, 0)
    put("vrpn_messages", "cookie", cookie)
    put("vrpn_messages", "description", header + struct.pack(">i", 4) + b"abc\x00")
    put("vrpn_messages", "bad_length", struct.pack(">iiiiii", 3, 0, 0, 0, 0, 0))


if __name__ == "__main__":
    main()
