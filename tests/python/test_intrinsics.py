"""Intrinsic calibration from Python: render board views, calibrate, compare with the truth; errors."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

import irmocap

TRUTH = irmocap.CameraModel(640, 480, 800.0, 801.5, 327.3, 236.1, [-0.25, 0.08, 0.0008, -0.0005, -0.01])
BOARD = irmocap.CalibrationBoard(9, 6, 25.0)


def rotation(axis_angle) -> np.ndarray:
    """Rodrigues: axis * angle (radians) -> 3x3 rotation."""
    v = np.asarray(axis_angle, dtype=float)
    angle = np.linalg.norm(v)
    if angle == 0.0:
        return np.eye(3)
    k = v / angle
    cross = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * cross + (1 - np.cos(angle)) * cross @ cross


def board_pose(centre_in_cam, ax_deg, ay_deg, az_deg):
    """cam_from_board with the board's corner centre at centre_in_cam (mm)."""
    r = rotation([0, 0, np.radians(az_deg)]) @ rotation([np.radians(ax_deg), 0, 0]) @ rotation([0, np.radians(ay_deg), 0])
    centre_in_board = np.array([4 * 25.0, 2.5 * 25.0, 0.0])
    return r, np.asarray(centre_in_cam, dtype=float) - r @ centre_in_board


def in_image(pose, margin_mm=25.0) -> bool:
    r, t = pose
    x0, x1, y0, y1 = -25.0 - margin_mm, 9 * 25.0 + margin_mm, -25.0 - margin_mm, 6 * 25.0 + margin_mm
    s = np.linspace(0, 1, 15)[:, None]
    outline = np.vstack([np.hstack([x0 + s * (x1 - x0), np.full_like(s, y), np.zeros_like(s)]) for y in (y0, y1)] +
                        [np.hstack([np.full_like(s, x), y0 + s * (y1 - y0), np.zeros_like(s)]) for x in (x0, x1)])
    pixels = TRUTH.project(outline @ r.T + t)
    return bool(np.all(np.isfinite(pixels)) and np.all(pixels > 3) and np.all(pixels[:, 0] < 636) and np.all(pixels[:, 1] < 476))


def varied_poses(count: int, seed: int):
    rng = np.random.default_rng(seed)
    poses, k, attempts = [], 0, 0
    while len(poses) < count:
        attempts += 1
        if attempts > 300:  # no board fits this image region at the drawn distances: next region
            k, attempts = k + 1, 0
        u = ((k % 3) + rng.uniform()) / 3 * 640
        v = (((k // 3) % 3) + rng.uniform()) / 3 * 480
        z = rng.uniform(330, 600)
        n = TRUTH.normalized_from_pixels(np.array([[u, v]]))[0]
        tilt, direction = rng.uniform(15, 40), rng.uniform(0, 2 * np.pi)
        pose = board_pose([n[0] * z, n[1] * z, z], tilt * np.cos(direction), tilt * np.sin(direction), rng.uniform(-20, 20))
        if in_image(pose):
            poses.append(pose)
            k, attempts = k + 1, 0
    return poses


@pytest.fixture(scope="module")
def views():
    poses = varied_poses(15, seed=3)
    images = [irmocap.render_board_image(TRUTH, pose, BOARD, seed=i) for i, pose in enumerate(poses)]
    return poses, images


def test_render_board_image_is_a_deterministic_grey_image(views):
    poses, images = views
    assert images[0].shape == (480, 640) and images[0].dtype == np.uint8
    again = irmocap.render_board_image(TRUTH, poses[0], BOARD, seed=0)
    assert np.array_equal(again, images[0])
    # Black and white squares at the truth's projections of two square centres (no noise, no blur).
    clean = irmocap.render_board_image(TRUTH, poses[0], BOARD, noise_sigma=0.0, blur_sigma_px=0.0)
    r, t = poses[0]
    centres = np.array([[-12.5, -12.5, 0.0], [12.5, -12.5, 0.0]])
    pixels = np.rint(TRUTH.project(centres @ r.T + t)).astype(int)
    assert clean[pixels[0, 1], pixels[0, 0]] == 30 and clean[pixels[1, 1], pixels[1, 0]] == 220


def test_calibration_recovers_the_camera(views):
    poses, images = views
    result = irmocap.calibrate_intrinsics(images, BOARD)
    assert result.ok, result.summary()
    assert result.num_used_views == len(images)
    model = result.camera_model
    assert (model.width, model.height) == (640, 480)
    assert abs(model.fx / TRUTH.fx - 1) < 0.002 and abs(model.fy / TRUTH.fy - 1) < 0.002
    assert result.rms_px < 0.1
    assert [v.status for v in result.views] == [irmocap.ViewStatus.USED] * len(images)
    corners = BOARD.corners_in_board()
    truth_px = np.vstack([TRUTH.project(corners @ r.T + t) for r, t in poses])
    error = np.linalg.norm(model.undistort_pixels(truth_px) - TRUTH.undistort_pixels(truth_px), axis=1)
    assert error.max() < 0.1, error.max()
    # The detected corners are the truth's projections, in board order (or turned by 180 degrees).
    detected = result.views[0].corners_px
    expected = truth_px[: BOARD.num_corners]
    assert detected.shape == (54, 2)
    assert min(np.abs(detected - expected).max(), np.abs(detected[::-1] - expected).max()) < 0.3
    rotation_est, translation_est = result.views[0].cam_from_board
    assert rotation_est.shape == (3, 3) and translation_est.shape == (3,)


def test_rejected_views_say_why(views):
    _, images = views
    blank = np.full((480, 640), 90, np.uint8)
    result = irmocap.calibrate_intrinsics(images[:6] + [blank], BOARD)
    assert result.ok
    assert result.views[6].status == irmocap.ViewStatus.NOT_FOUND
    assert "image 6: the board (9 x 6 inner corners) was not found" in result.views[6].reason
    few = irmocap.calibrate_intrinsics(images[:2], BOARD)
    assert not few.ok
    assert "only 2 usable views of 2 (need at least 5)" in few.errors[0]
    lenient = irmocap.calibrate_intrinsics(images[:3], BOARD, min_views=3, fix_k3=True)
    assert lenient.num_used_views == 3


def test_bad_input_is_a_clear_error(views):
    _, images = views
    with pytest.raises(ValueError, match=r"images\[1\] must be a 2-D uint8 array"):
        irmocap.calibrate_intrinsics([images[0], images[1].astype(np.float32)], BOARD)
    with pytest.raises(ValueError, match="min_views must be >= 3"):
        irmocap.calibrate_intrinsics(images, BOARD, min_views=1)
    with pytest.raises(TypeError, match="IntrinsicsOptions has no option 'max_blur'"):
        irmocap.calibrate_intrinsics(images, BOARD, max_blur=3)
    with pytest.raises(ValueError, match="square_mm must be positive"):
        irmocap.CalibrationBoard(9, 6, 0.0)
    with pytest.raises(ValueError, match="cam_from_board must be a"):
        irmocap.render_board_image(TRUTH, np.eye(3), BOARD)
    with pytest.raises(ValueError, match="blur_sigma_px"):
        irmocap.render_board_image(TRUTH, (np.eye(3), [0, 0, 500]), BOARD, blur_sigma_px=-1)


def test_image_files_round_trip(views, tmp_path):
    _, images = views
    for i in range(2):
        irmocap.write_grey_image(tmp_path / f"view_{i}.png", images[i])
    files = irmocap.list_image_files(tmp_path)
    assert [f.name for f in files] == ["view_0.png", "view_1.png"]
    back = irmocap.read_grey_images(files)
    assert all(np.array_equal(a, b) for a, b in zip(back, images[:2]))
    with pytest.raises(irmocap.FileError, match="absent.png: file not found"):
        irmocap.read_grey_images([tmp_path / "absent.png"])
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(irmocap.FileError, match="no images"):
        irmocap.list_image_files(empty)


def test_calibration_releases_the_gil(views):
    _, images = views
    images = images * 2  # long enough to see: about half a second
    done = threading.Event()
    duration = []

    def calibrate():
        start = time.perf_counter()
        irmocap.calibrate_intrinsics(images, BOARD, duplicate_corner_px=0.0)
        duration.append(time.perf_counter() - start)
        done.set()

    worker = threading.Thread(target=calibrate)
    last, longest_gap = time.perf_counter(), 0.0
    worker.start()
    while not done.is_set():  # this thread keeps running while C++ calibrates
        now = time.perf_counter()
        longest_gap, last = max(longest_gap, now - last), now
    worker.join()
    assert duration[0] > 0.2
    assert longest_gap < 0.5 * duration[0], (longest_gap, duration[0])
