"""Every recorded image carries the CRC-32 of its pixels in frames.csv; a replay delivers an image
that does not match as missing, with a frame_corrupt event -- never as wrong pixels (issue 16).

FFV1 decodes flipped bits into wrong pixels without a word (60 of 60 damaged recordings replayed
silently); a PNG rewritten with other pixels is a valid PNG. Both are caught by the checksum.
"""

from __future__ import annotations

import shutil
import struct
import zlib

import numpy as np
import pytest

import irmocap
from irmocap import simulate

FRAMES = 24


@pytest.fixture(scope="module")
def recordings(tmp_path_factory):
    root = tmp_path_factory.mktemp("integrity")
    rng = np.random.default_rng(3)
    markers = np.array([0.0, 0.0, 1000.0]) + rng.uniform(-300, 300, size=(FRAMES, 12, 3))
    out = {}
    for storage in ("ffv1", "png"):
        irmocap.render_session(root / storage, simulate.thesis_rig(2), markers, 100.0, storage=storage)
        out[storage] = root / storage
    return out


def replay(folder):
    """(images per frame: [camera] array or None, frame_corrupt events, error or None)."""
    frames, events, error = [], [], None
    try:
        with irmocap.Session(source=f"replay:{folder}") as session:
            for fc in session:
                frames.append([None if fc.image(c) is None else np.array(fc.image(c)) for c in range(2)])
                events += [e for e in session.source_events() if "CORRUPT" in str(e.kind)]
            events += [e for e in session.source_events() if "CORRUPT" in str(e.kind)]
    except irmocap.FileError as e:
        error = str(e)
    return frames, events, error


def test_frames_csv_holds_a_checksum_per_image(recordings):
    for folder in recordings.values():
        header = (folder / "frames.csv").read_text().splitlines()[0]
        assert header == "frame,cam0_t_ns,cam1_t_ns,cam0_crc32,cam1_crc32"
        frames, events, error = replay(folder)
        assert error is None and not events and len(frames) == FRAMES
        assert all(image is not None for images in frames for image in images)


def test_flipped_bits_in_ffv1_never_replay_as_wrong_pixels(recordings, tmp_path):
    clean, _, _ = replay(recordings["ffv1"])
    rng = np.random.default_rng(11)
    detected = 0
    for trial in range(12):
        folder = tmp_path / f"damaged{trial}"
        shutil.copytree(recordings["ffv1"], folder)
        video = folder / "cam1.mkv"
        data = bytearray(video.read_bytes())
        for _ in range(int(rng.integers(1, 21))):  # 1-20 flipped bits in the frame data (past the headers)
            at = int(rng.integers(len(data) // 4, len(data)))
            data[at] ^= 1 << int(rng.integers(0, 8))
        video.write_bytes(bytes(data))
        frames, events, error = replay(folder)
        wrong = [f for f, images in enumerate(frames)
                 for c in range(2) if images[c] is not None and not np.array_equal(images[c], clean[f][c])]
        assert not wrong, f"trial {trial}: frames {wrong} replayed with wrong pixels"
        missing = [f for f, images in enumerate(frames) if images[1] is None]
        assert len(events) == len(missing), (events, missing)
        for event in events:
            assert event.camera == 1 and "cam1.mkv" in event.message and "delivered as missing" in event.message
        detected += bool(events) or error is not None
    print(f"{detected} of 12 damaged recordings noticed")
    assert detected >= 6, f"only {detected} of 12 damaged recordings were noticed"


def png_bytes(image: np.ndarray) -> bytes:
    """A valid grey PNG of `image` (a rewritten file: PNG's own CRCs all hold)."""
    def chunk(kind, payload):
        return struct.pack(">I", len(payload)) + kind + payload + struct.pack(">I", zlib.crc32(kind + payload))
    h, w = image.shape
    raw = b"".join(b"\x00" + image[y].tobytes() for y in range(h))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def test_a_png_rewritten_with_other_pixels_is_delivered_missing(recordings, tmp_path):
    folder = tmp_path / "edited"
    shutil.copytree(recordings["png"], folder)
    clean, _, _ = replay(recordings["png"])
    edited = clean[5][0].copy()
    edited[100, 200] ^= 0x40
    (folder / "cam0" / "000005.png").write_bytes(png_bytes(edited))
    frames, events, error = replay(folder)
    assert error is None and len(frames) == FRAMES
    assert frames[5][0] is None and frames[5][1] is not None
    assert [(e.camera, e.camera_name) for e in events] == [(0, "cam0")]
    assert "frame 5 of camera 'cam0' is damaged" in events[0].message
    assert all(np.array_equal(frames[f][c], clean[f][c]) for f in range(FRAMES) for c in range(2) if f != 5 or c != 0)


def test_a_damaged_checksum_column_is_named(recordings, tmp_path):
    folder = tmp_path / "badcsv"
    shutil.copytree(recordings["png"], folder)
    lines = (folder / "frames.csv").read_text().splitlines()
    lines[3] = lines[3].rsplit(",", 1)[0] + ",zz"
    (folder / "frames.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(irmocap.FileError, match=r"frames.csv:4: field 'cam1_crc32' is not a checksum"):
        irmocap.Session(source=f"replay:{folder}")
