"""Bad bytes in files we read (issue 16): every error a FileError naming the file, never a
UnicodeDecodeError or a stray C++ message; lab files' Latin-1 labels read as what they say."""

from __future__ import annotations

import numpy as np
import pytest

import irmocap


def write_points(path, labels):
    positions = np.arange(2 * len(labels) * 3, dtype=float).reshape(2, len(labels), 3) + 100.0
    irmocap.write_c3d(path, labels, positions, 100.0)
    return positions


def test_latin1_c3d_labels_read_as_latin1(tmp_path):
    """Vicon Nexus on Windows writes labels in Latin-1 ('Müller:LASI' with ü as 0xFC)."""
    path = tmp_path / "latin1.c3d"
    write_points(path, ["MxllerLASI", "RASI"])
    data = path.read_bytes()
    assert data.count(b"MxllerLASI") == 1
    path.write_bytes(data.replace(b"MxllerLASI", b"M\xfcllerLASI"))
    assert irmocap.read_c3d(path)["labels"] == ["MüllerLASI", "RASI"]


def test_latin1_trc_labels_read_as_latin1(tmp_path):
    path = tmp_path / "latin1.trc"
    irmocap.write_trc(path, ["MxllerLASI", "RASI"], np.ones((2, 2, 3)), 100.0)
    data = path.read_bytes()
    path.write_bytes(data.replace(b"MxllerLASI", b"M\xfcllerLASI"))
    assert irmocap.read_trc(path)["labels"] == ["MüllerLASI", "RASI"]


def test_a_message_quoting_non_utf8_bytes_is_a_file_error(tmp_path):
    """The C++ message quotes the file's Units field; its bytes are not UTF-8."""
    path = tmp_path / "units.trc"
    irmocap.write_trc(path, ["A"], np.ones((2, 1, 3)), 100.0)
    lines = path.read_bytes().split(b"\n")
    assert b"\tmm\t" in lines[2]
    lines[2] = lines[2].replace(b"\tmm\t", b"\tm\xff\xfe\t")
    path.write_bytes(b"\n".join(lines))
    with pytest.raises(irmocap.FileError) as error:
        irmocap.read_trc(path)
    assert "units.trc" in str(error.value) and "\ufffd" in str(error.value)


# --- C3D: counts, scales and rates checked before use (issue 16) -------------------------------

def parameter_data_at(data: bytes, name: bytes, group_id: int = 1) -> int:
    """Byte offset of the data of parameter `name` in group `group_id` of a C3D we wrote."""
    at = 512 + 4
    while True:
        nchars, pid = data[at], data[at + 1] - 256 if data[at + 1] > 127 else data[at + 1]
        offset_at = at + 2 + nchars
        if pid == group_id and data[at + 2:offset_at] == name:
            ndims = data[offset_at + 3]
            return offset_at + 4 + ndims
        offset = int.from_bytes(data[offset_at:offset_at + 2], "little", signed=True)
        assert offset > 0, f"{name!r} not found"
        at = offset_at + offset


def patched_c3d(tmp_path, name: bytes, value: bytes, type_code: int | None = None) -> "Path":
    path = tmp_path / f"patched_{name.decode().lower()}_{value.hex()}.c3d"
    write_points(path, ["A", "B", "C"])
    data = bytearray(path.read_bytes())
    at = parameter_data_at(bytes(data), name)
    if type_code is not None:  # a scalar: [type][ndims = 0] just before its data
        assert data[at - 1] == 0
        data[at - 2] = type_code & 0xFF
    data[at:at + len(value)] = value
    path.write_bytes(bytes(data))
    return path


def test_a_retyped_point_count_is_refused_before_anything_is_allocated(tmp_path):
    """POINT:USED retyped to the float 5e8 once made the reader resize two label vectors to 5e8
    entries (16 GB each) before it looked at the file's size."""
    import struct
    path = patched_c3d(tmp_path, b"USED", struct.pack("<f", 5e8), type_code=4)
    with pytest.raises(irmocap.FileError, match=r"POINT:USED is 5e\+08; a whole number from 0 to 65535"):
        irmocap.read_c3d(path)
    path = patched_c3d(tmp_path, b"USED", struct.pack("<f", 2.5), type_code=4)
    with pytest.raises(irmocap.FileError, match="POINT:USED is 2.5"):
        irmocap.read_c3d(path)


@pytest.mark.parametrize("scale", [float("nan"), float("inf"), 0.0])
def test_a_scale_that_is_no_number_is_refused(tmp_path, scale):
    """A NaN, infinite or zero POINT:SCALE used to read every sample as missing, silently."""
    import struct
    with pytest.raises(irmocap.FileError, match="POINT:SCALE is"):
        irmocap.read_c3d(patched_c3d(tmp_path, b"SCALE", struct.pack("<f", scale)))


@pytest.mark.parametrize("rate", [float("inf"), float("nan"), -100.0, 0.0, 1e9])
def test_a_rate_that_is_no_frame_rate_is_refused(tmp_path, rate):
    import struct
    with pytest.raises(irmocap.FileError, match="POINT:RATE is .* not a frame rate"):
        irmocap.read_c3d(patched_c3d(tmp_path, b"RATE", struct.pack("<f", rate)))


@pytest.mark.parametrize("block", [1, 2])
def test_a_data_start_inside_the_header_or_parameters_is_refused(tmp_path, block):
    """DATA_START = 1 used to read the header as 3D data."""
    with pytest.raises(irmocap.FileError, match=f"POINT:DATA_START is block {block}, inside the header or the parameter"):
        irmocap.read_c3d(patched_c3d(tmp_path, b"DATA_START", block.to_bytes(2, "little")))


def test_the_writer_refuses_frame_numbers_a_c3d_header_cannot_hold(tmp_path):
    """A first_frame above 65535 was written and read back wrong (16-bit header fields)."""
    positions = np.ones((3, 1, 3))
    for first in (70000, 65534):
        with pytest.raises(ValueError, match="a C3D header numbers frames from 1 to 65535"):
            irmocap.write_c3d(tmp_path / f"f{first}.c3d", ["A"], positions, 100.0, first_frame=first)
        assert not (tmp_path / f"f{first}.c3d").exists()
    irmocap.write_c3d(tmp_path / "ok.c3d", ["A"], positions, 100.0, first_frame=65533)
    assert irmocap.read_c3d(tmp_path / "ok.c3d")["first_frame"] == 65533


def test_long_descriptions_are_kept_not_cut(tmp_path):
    """Descriptions over 32 characters were cut without a word; C3D holds up to 255."""
    long = "left anterior superior iliac spine, palpated"  # 44 characters
    path = tmp_path / "described.c3d"
    irmocap.write_c3d(path, ["LASI", "RASI"], np.ones((2, 2, 3)), 100.0, descriptions=[long, "short"])
    assert irmocap.read_c3d(path)["descriptions"] == [long, "short"]
    ezc3d = pytest.importorskip("ezc3d")
    assert [d.strip() for d in ezc3d.c3d(str(path))["parameters"]["POINT"]["DESCRIPTIONS"]["value"]] == [long, "short"]
    with pytest.raises(ValueError, match="C3D holds at most 255"):
        irmocap.write_c3d(tmp_path / "too_long.c3d", ["A"], np.ones((1, 1, 3)), 100.0, descriptions=["x" * 256])


# --- Only regular files are read: a FIFO used to block replay forever -------------------------

def run_python(code: str, timeout_s: float = 30.0):
    import subprocess
    import sys
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout_s)


@pytest.mark.parametrize("reader, suffix", [("irmocap.read_c3d", ".c3d"), ("irmocap.read_trc", ".trc"),
                                            ("irmocap.read_raw", ".raw"), ("irmocap.Rig.load", ".toml"),
                                            ("irmocap.load_models", ".toml"), ("irmocap.MocapConfig.load", ".mocap")])
def test_a_fifo_or_a_folder_is_refused_by_name_not_read(tmp_path, reader, suffix):
    import os
    fifo = tmp_path / f"pipe{suffix}"
    os.mkfifo(fifo)
    folder = tmp_path / f"folder{suffix}"
    folder.mkdir()
    code = f"""
import irmocap
for path, kind in (({str(fifo)!r}, "a FIFO"), ({str(folder)!r}, "a folder")):
    try:
        {reader}(path)
    except irmocap.FileError as error:
        assert path in str(error) and kind in str(error) and "not a regular file" in str(error), str(error)
    else:
        raise SystemExit("no error for " + path)
print("refused")
"""
    result = run_python(code)  # a reader that opened the FIFO would block here: the timeout fails the test
    assert result.returncode == 0 and "refused" in result.stdout, result.stdout + result.stderr


def test_a_replayed_image_that_is_a_fifo_or_a_folder_is_refused(small_session, tmp_path):
    import os
    import shutil
    folder = tmp_path / "session"
    shutil.copytree(small_session, folder)
    (folder / "cam1" / "000004.png").unlink()
    os.mkfifo(folder / "cam1" / "000004.png")
    (folder / "cam0" / "000002.png").unlink()
    (folder / "cam0" / "000002.png").mkdir()  # a folder: its size once reached the allocator as 2^63
    code = f"""
import irmocap
try:
    for fc in irmocap.Session(source="replay:{folder}"):
        pass
except irmocap.FileError as error:
    print("refused:", error)
"""
    result = run_python(code)
    assert "refused:" in result.stdout, result.stdout + result.stderr
    assert "cam0/000002.png: is a folder, not a regular file" in result.stdout


def broken_png(whole: bytes, how: str) -> bytes:
    """`whole` cut in half, or its deflate data scrambled under a recomputed (valid) CRC."""
    import struct
    import zlib
    if how == "truncated":
        return whole[: len(whole) // 2]
    at = 8 + 25  # the signature and the IHDR chunk: the first IDAT
    length, kind = struct.unpack(">I4s", whole[at:at + 8])
    assert kind == b"IDAT"
    data = bytearray(whole[at + 8:at + 8 + length])
    for i in range(2, len(data), 7):
        data[i] ^= 0x5A
    chunk = struct.pack(">I4s", length, kind) + bytes(data) + struct.pack(">I", zlib.crc32(kind + bytes(data)))
    return whole[:at] + chunk + whole[at + 12 + length:]


@pytest.mark.parametrize("how", ["truncated", "scrambled"])
def test_a_broken_png_in_a_session_is_our_one_error_and_no_libpng_text(small_session, tmp_path, how):
    """libpng (through OpenCV's decoder) once printed "libpng error: ..." to stderr before our error."""
    import os
    import shutil
    import subprocess
    import sys
    folder = tmp_path / "session"
    shutil.copytree(small_session, folder)
    image = folder / "cam1" / "000004.png"
    image.write_bytes(broken_png(image.read_bytes(), how))
    result = subprocess.run([sys.executable, "-c", "from irmocap.cli import main; main()", "replay", str(folder)],
                            capture_output=True, text=True, timeout=120, env=os.environ.copy())
    assert result.returncode == 1, result.stdout + result.stderr
    assert "libpng" not in result.stderr and "libpng" not in result.stdout, result.stderr
    error = " ".join(result.stderr.split())
    assert f"Error: {image}: not a readable PNG image (" in error, result.stderr
    assert "frame 4 of camera 'cam1'" in error and "re-record" in error, result.stderr
    if how == "truncated":
        assert "truncated" in error, result.stderr
    assert "Traceback" not in result.stderr


# --- Rigs, actors, sessions: integers checked before they narrow, numbers finite --------------

def rig_text(tmp_path) -> str:
    from irmocap import simulate
    path = tmp_path / "good_rig.toml"
    simulate.thesis_rig(2).save(path)
    return path.read_text()


@pytest.mark.parametrize("old, new, message", [
    ("width = 640", "width = 4294967936", r"key 'width' is 4294967936; it must be from 1 to 16384"),  # wrapped to 640
    ("width = 640", "width = 0", r"key 'width' is 0; it must be from 1 to 16384"),
    ("translation = [", "translation = [inf, ", r"key 'translation' must be an array of 3 finite numbers"),
    ("fx = ", "fx = nan #", r"key 'fx' must be a finite number"),
])
def test_a_rig_with_impossible_numbers_is_refused(tmp_path, old, new, message):
    text = rig_text(tmp_path)
    assert old in text
    bad = text.replace(old, new, 1)
    if "translation = [inf" in bad:  # keep three numbers: drop the first original one
        head, _, tail = bad.partition("translation = [inf, ")
        bad = head + "translation = [inf, " + tail.split(",", 1)[1]
    path = tmp_path / "rig.toml"
    path.write_text(bad)
    with pytest.raises(irmocap.FileError, match=message):
        irmocap.Rig.load(path)


def test_a_rig_as_big_as_100000_pixels_a_side_is_refused_before_allocating(tmp_path):
    """width = height = 100000 once reached 9.9 GB."""
    path = tmp_path / "rig.toml"
    path.write_text(rig_text(tmp_path).replace("width = 640", "width = 100000").replace("height = 480", "height = 100000"))
    with pytest.raises(irmocap.FileError, match="key 'width' is 100000"):
        irmocap.Rig.load(path)
    path.write_text(rig_text(tmp_path).replace("width = 640", "width = 16384").replace("height = 480", "height = 16384"))
    with pytest.raises(irmocap.FileError, match="16384 x 16384 pixels; a camera image is at most 67108864 pixels"):
        irmocap.Rig.load(path)


@pytest.mark.parametrize("depth", [2147483648, 8000000, -2])
def test_an_actor_history_depth_out_of_range_is_refused(tmp_path, depth):
    """2147483648 once wrapped negative and disabled the check; 8 million took 3.8 GB."""
    config = irmocap.SyntheticActor().config()
    path = tmp_path / "actor.mocap"
    config.save(path)
    text = path.read_text()
    assert "depth = " in text
    import re
    path.write_text(re.sub(r"(?m)^depth = -?\d+", f"depth = {depth}", text, count=1))
    with pytest.raises(irmocap.FileError, match=f"key 'depth' is {depth}; it must be from -1 to 100000"):
        irmocap.MocapConfig.load(path)


def test_a_raw_record_count_the_file_cannot_hold_is_refused(tmp_path):
    path = tmp_path / "take.raw"
    path.write_text("# irmocap RAW\n4000000000\n" + "1 2 3\n" * 20)
    with pytest.raises(irmocap.FileError, match="4000000000 records cannot fit in"):
        irmocap.read_raw(path)
    path.write_text("1\n" + "inf 2 3\n" + "1 2 3\n" * 19)
    with pytest.raises(irmocap.FileError, match="'inf' is not a number"):
        irmocap.read_raw(path)


def test_a_trc_row_shorter_than_its_markers_is_refused(tmp_path):
    """Positions are kept per marker and row: rows must carry their markers' fields, or a header of
    many markers over many short rows would cost thousands of bytes a byte."""
    path = tmp_path / "short.trc"
    irmocap.write_trc(path, ["A", "B", "C"], np.ones((3, 3, 3)), 100.0)
    lines = path.read_text().split("\n")
    lines[6] = "2\t0.01\t1\t1"  # frame 2 with one field of its three markers
    path.write_text("\n".join(lines))
    with pytest.raises(irmocap.FileError, match=r"short.trc:7: has 4 fields; with 3 markers a row has 11"):
        irmocap.read_trc(path)


# --- Files we write and files a session names ---------------------------------------------------

def test_an_atomic_write_never_writes_through_a_planted_file(tmp_path):
    """The temporary file was <path>.tmp-<pid>, opened without O_EXCL: a symlink planted under
    that name was written through. It is now a new file of a random name."""
    import os
    from irmocap import simulate
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me\n")
    target = tmp_path / "rig.toml"
    os.symlink(victim, tmp_path / f"rig.toml.tmp-{os.getpid()}")
    simulate.thesis_rig(2).save(target)
    assert victim.read_text() == "keep me\n"
    assert len(irmocap.Rig.load(target)) == 2
    leftovers = [p.name for p in tmp_path.iterdir() if ".tmp-" in p.name and not p.is_symlink()]
    assert leftovers == []


@pytest.mark.parametrize("old, new, message", [
    ('rig = "rig.toml"', 'rig = "/etc/passwd"', r"key 'rig' is '/etc/passwd'; name a file inside the session folder"),
    ('rig = "rig.toml"', 'rig = "../../rig.toml"', r"key 'rig' is '../../rig.toml'; name a file inside"),
    ('cameras = ["cam0", "cam1"]', 'cameras = ["cam0", "../cam1"]', r"holds '../cam1'; a camera name is a plain folder"),
])
def test_a_session_naming_files_outside_its_folder_is_refused(small_session, tmp_path, old, new, message):
    import shutil
    folder = tmp_path / "session"
    shutil.copytree(small_session, folder)
    toml = folder / "session.toml"
    text = toml.read_text()
    assert old in text, text
    toml.write_text(text.replace(old, new))
    with pytest.raises(irmocap.FileError, match=message):
        irmocap.Session(source=f"replay:{folder}")
