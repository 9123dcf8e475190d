"""The Python Session contract: iteration, modules, callbacks, determinism, images, errors."""

from __future__ import annotations

import shutil
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import irmocap
from irmocap import simulate


def test_iteration_yields_every_frame_in_order_with_arrays(small_session):
    with irmocap.Session(source=f"replay:{small_session}") as s:
        assert s.frame_count == 40
        assert s.module_names == ["detect", "reconstruct", "drift"]
        indices = []
        for fc in s:
            indices.append(fc.index)
            assert fc.markers3d.dtype == np.float64 and fc.markers3d.shape[1] == 3
            assert len(fc.markers2d) == 2 and fc.markers2d[0].shape[1] == 2
            assert fc.timestamps_ns.shape == (2,)
            assert set(fc.timings_ms) == {"detect", "reconstruct", "drift"}
            assert fc.pipeline_ms > 0
    assert indices == list(range(40))


def test_images_are_zero_copy_read_only_views_that_outlive_the_frame(small_session):
    kept = []
    with irmocap.Session(source=f"replay:{small_session}") as s:
        for fc in s:
            image = fc.image(0)
            assert image.shape == (480, 640) and image.dtype == np.uint8
            assert not image.flags.writeable
            assert not image.flags.owndata  # a view of the pooled frame buffer
            if fc.index < 3:
                kept.append((image, image.copy()))
    # 40 frames went through a pool of 8 buffers, yet the held views still show their own frames.
    assert len(kept) == 3
    for view, copy in kept:
        assert np.array_equal(view, copy)
    assert not np.array_equal(kept[0][0], kept[2][0])


def test_replay_is_bit_identical_and_png_equals_ffv1(small_session, tmp_path):
    def run(folder):
        out = []
        with irmocap.Session(source=f"replay:{folder}") as s:
            for fc in s:
                out.append(fc.markers3d.tobytes())
        return out

    video = simulate.render_walking_session(tmp_path / "ffv1", num_cameras=2, max_frames=40, storage="ffv1")
    assert (video / "cam0.mkv").exists()
    a, b, c = run(small_session), run(small_session), run(video)
    assert a == b
    assert a == c


class Recorder(irmocap.Module):
    def __init__(self):
        super().__init__()
        self.indices = []
        self.counts = []

    def name(self):
        return "recorder"

    def process(self, frame):
        self.indices.append(frame.index)
        self.counts.append(len(frame.markers3d))
        if frame.index == 5:
            frame.add_event("five")


def test_python_module_sees_every_frame_in_order_after_the_builtin_stages(small_session):
    module = Recorder()
    s = irmocap.Session(source=f"replay:{small_session}")
    s.add_module(module)
    assert s.module_names == ["detect", "reconstruct", "drift", "recorder"]
    events = {}
    for fc in s:
        if fc.events:
            events[fc.index] = fc.events
        assert "recorder" in fc.timings_ms
    assert module.indices == list(range(40))
    assert all(c > 10 for c in module.counts)
    assert events[5][0][2] == "five"


class Broken(irmocap.Module):
    def name(self):
        return "broken"

    def process(self, frame):
        raise RuntimeError("bad module")


def test_a_raising_python_module_becomes_an_event(small_session):
    s = irmocap.Session(source=f"replay:{small_session}")
    s.add_module(Broken())
    errors = [e for fc in s for e in fc.events if e[0] == irmocap.EventKind.MODULE_ERROR]
    assert len(errors) == 40
    assert "bad module" in errors[0][2]


def test_callable_sees_frames_in_order_and_a_slow_one_is_dropped_not_waited_for(small_session):
    seen = []
    # A queue that holds the whole replay: however the machine schedules the callback thread,
    # a fast callback loses nothing (with a short queue a starved thread may see a drop).
    s = irmocap.Session(source=f"replay:{small_session}", callback_queue=64)
    s.add_module(lambda fc: seen.append(fc.index))
    s.run()
    assert seen == list(range(40)), "a fast callback sees every frame"

    slow_seen = []
    recorder = Recorder()

    def slow(fc):
        slow_seen.append(fc.index)
        time.sleep(0.03)

    s = irmocap.Session(source=f"replay:{small_session}", callback_queue=2)
    s.add_module(recorder)
    s.add_module(slow)
    start = time.perf_counter()
    finished = threading.Event()

    def watch():
        while len(recorder.indices) < 40 and time.perf_counter() - start < 20:
            time.sleep(0.001)
        finished.set()

    watcher = threading.Thread(target=watch)
    watcher.start()
    s.run()
    watcher.join()
    pipeline_s = time.perf_counter() - start
    stats = s.stats
    assert stats["frames_processed"] == 40
    assert stats["callback_dropped"] > 0
    assert stats["callback_delivered"] + stats["callback_dropped"] == 40
    assert slow_seen == sorted(slow_seen) and slow_seen[-1] == 39
    assert len(slow_seen) < 40
    assert pipeline_s < 40 * 0.03, "the pipeline did not wait for the slow callback"


def test_a_raising_callback_is_reported_by_run(small_session):
    s = irmocap.Session(source=f"replay:{small_session}")

    def bad(fc):
        raise ValueError("callback failed")

    s.add_module(bad)
    with pytest.raises(Exception, match="callback failed"):
        s.run()


def copy_session(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def test_missing_image_names_the_file(small_session, tmp_path):
    folder = copy_session(small_session, tmp_path / "missing")
    (folder / "cam1" / "000007.png").unlink()
    with pytest.raises(irmocap.FileError, match=r"cam1/000007\.png: image missing"):
        for _ in irmocap.Session(source=f"replay:{folder}"):
            pass


def test_corrupt_image_names_the_file(small_session, tmp_path):
    folder = copy_session(small_session, tmp_path / "corrupt")
    path = folder / "cam0" / "000003.png"
    path.write_bytes(path.read_bytes()[:200])  # truncated PNG
    with pytest.raises(irmocap.FileError, match=r"cam0/000003\.png: not a readable PNG image \(the file ends before "
                                                r"the image does \(truncated\)\): frame 3 of camera 'cam0'"):
        for _ in irmocap.Session(source=f"replay:{folder}"):
            pass


def test_rig_with_a_missing_key_names_key_and_camera(small_session, tmp_path):
    folder = copy_session(small_session, tmp_path / "rigkey")
    text = (folder / "rig.toml").read_text()
    lines = [line for line in text.splitlines() if not line.startswith("cy =")]
    (folder / "rig.toml").write_text("\n".join(lines))
    with pytest.raises(irmocap.FileError, match=r"rig\.toml: camera 'cam0': missing required key 'cy'"):
        irmocap.Session(source=f"replay:{folder}")
    assert issubclass(irmocap.FileError, ValueError)


def test_session_cameras_not_matching_the_rig_are_named(small_session, tmp_path):
    folder = copy_session(small_session, tmp_path / "mismatch")
    rig = irmocap.Rig.load(folder / "rig.toml")
    other = irmocap.Rig([rig[0], irmocap.Camera("side", rig[1].model, rig[1].rotation, rig[1].translation)])
    other.save(tmp_path / "other_rig.toml")
    with pytest.raises(irmocap.FileError, match=r"has no camera 'cam1'"):
        irmocap.Session(source=f"replay:{folder}", rig=str(tmp_path / "other_rig.toml"))
    small = irmocap.Rig([irmocap.Camera(c.name, irmocap.CameraModel(320, 240, 300, 300, 160, 120), c.rotation,
                                        c.translation) for c in rig.cameras])
    small.save(tmp_path / "small_rig.toml")
    with pytest.raises(irmocap.FileError, match=r"camera 'cam0' is 320x240 but .* delivers 640x480"):
        irmocap.Session(source=f"replay:{folder}", rig=str(tmp_path / "small_rig.toml"))


def test_truncated_video_names_the_file(tmp_path):
    folder = simulate.render_walking_session(tmp_path / "video", num_cameras=2, max_frames=30, storage="ffv1")
    video = folder / "cam0.mkv"
    video.write_bytes(video.read_bytes()[: video.stat().st_size // 2])
    with pytest.raises(irmocap.FileError, match=r"cam0\.mkv.*(truncated|corrupt)"):
        for _ in irmocap.Session(source=f"replay:{folder}"):
            pass


def test_bad_source_and_options_are_value_errors(tmp_path):
    with pytest.raises(irmocap.FileError, match="not a session folder"):
        irmocap.Session(source=f"replay:{tmp_path / 'nothing'}")
    with pytest.raises(ValueError, match="unknown source"):
        irmocap.Session(source="gige:cam")
    with pytest.raises(TypeError, match="no option 'treshold'"):
        irmocap.BlobDetectorOptions(treshold=3)
    with pytest.raises(ValueError):
        irmocap.BlobDetectorOptions(threshold=0)


def test_seek_restarts_at_the_frame(small_session):
    s = irmocap.Session(source=f"replay:{small_session}")
    it = iter(s)
    first = next(it)
    assert first.index == 0
    s.seek(30)
    assert next(it).index == 30
    s.stop()


def test_image_filter_learns_the_empty_volume_and_removes_glints(tmp_path):
    rig = simulate.thesis_rig(2)
    options = irmocap.SyntheticOptions(glints_per_camera=6, seed=3)
    rng = np.random.default_rng(1)
    positions = rng.uniform([-500, -500, 500], [500, 500, 1500], size=(10, 8, 3))
    folder = tmp_path / "glints"
    irmocap.render_session(str(folder), rig, positions, 100.0, options)
    empty_images, _ = irmocap.render_frame(rig, np.zeros((0, 3)), options, frame_index=1000)

    def blob_counts(session):
        return [sum(len(m) for m in fc.markers2d) for fc in session]

    plain = blob_counts(irmocap.Session(source=f"replay:{folder}"))
    filtered_session = irmocap.Session(source=f"replay:{folder}", filter=irmocap.ImageFilterOptions())
    for camera, image in enumerate(empty_images):
        filtered_session.learn_background(camera, image)
    filtered = blob_counts(filtered_session)
    clean_folder = tmp_path / "no_glints"
    irmocap.render_session(str(clean_folder), rig, positions, 100.0, irmocap.SyntheticOptions(seed=3))
    clean = blob_counts(irmocap.Session(source=f"replay:{clean_folder}"))
    assert all(p >= c + 10 for p, c in zip(plain, clean)), "glints add blobs without the filter"
    # With the learnt background the glints are gone. +-1: a marker passing over a glint may be
    # lost, and subtracting the background can split two touching markers into two blobs.
    assert all(abs(f - c) <= 1 for f, c in zip(filtered, clean)), (filtered, clean)
    assert sum(filtered) >= sum(clean) - 2
    with pytest.raises(ValueError, match="filter is off"):
        irmocap.Session(source=f"replay:{folder}").learn_background(0, empty_images[0])


def test_leaving_the_loop_early_stops_cleanly_with_python_modules_and_callbacks(small_session):
    """Stop while the pipeline thread wants the GIL (Python module, callback): no deadlock."""
    module = Recorder()
    seen = []
    with irmocap.Session(source=f"replay:{small_session}") as s:
        s.add_module(module)
        s.add_module(lambda fc: seen.append(fc.index))
        for fc in s:
            if fc.index == 3:
                break
    assert module.indices[:4] == [0, 1, 2, 3]
    s.close()
    with pytest.raises(ValueError, match="closed"):
        s.stats
    # Dropping a running session without stopping it must not hang either.
    t = irmocap.Session(source=f"replay:{small_session}")
    t.add_module(Recorder())
    next(iter(t))
    del t
