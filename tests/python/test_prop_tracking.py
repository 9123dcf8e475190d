"""Issue 20, item 4: props of a trial taught from its frames and found again among its unlabeled
points: a rigid 4-marker stick by the ModelRecognizer, a lone puck marker followed as it speeds up."""

from __future__ import annotations

import numpy as np

from irmocap.prop_tracking import PointFollower, teach_props, track_point_props, track_rigid_props
from irmocap.trial_subjects import TrialOwners


def rotation_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def scene(frames: int = 120, seed: int = 4):
    """(F, 12, 3): columns 0-3 a stick swinging about z, 4 a puck that slides then is shot
    (60 mm per frame) and vanishes at frame 100, 5-11 body-like points drifting slowly."""
    rng = np.random.default_rng(seed)
    stick = np.array([[0.0, 0, 0], [310, 0, 0], [720, 25, 0], [1180, -40, 30]])
    points = np.full((frames, 12, 3), np.nan)
    body = rng.uniform(-600, 600, (7, 3)) + [0, 1500, 1000]
    puck = np.array([900.0, 200.0, 0.0])
    for f in range(frames):
        points[f, :4] = stick @ rotation_z(0.02 * f).T + [0, 0, 300]
        speed = 1.0 if f < 60 else min(60.0, 5.0 * (f - 59))
        puck = puck + [speed, 0.3 * speed, 0.0]
        if f < 100:
            points[f, 4] = puck
        points[f, 5:] = body + 2.0 * f
    points[40, 2] = np.nan  # a stick marker hidden for a frame
    points += rng.normal(0.0, 0.3, points.shape)
    return points


def test_a_rigid_stick_and_a_lone_puck_are_found_in_every_frame_they_are_seen() -> None:
    points = scene()
    owners = TrialOwners("Ann", list(range(5, 12)), {"Stick": [0, 1, 2, 3], "Puck": [4]},
                         ["1", "2", "3", "4", "Puck"] + [f"M{i}" for i in range(7)])
    props = teach_props(points, owners)
    stick, puck = props
    assert stick.model is not None and stick.model.marker_names == ["1", "2", "3", "4"] and stick.taught_frame == 0
    assert puck.model is None and puck.taught_frame == 0
    # Shuffled columns: the props are found by shape and motion, not by the file's order.
    order = np.random.default_rng(9).permutation(points.shape[1])
    shuffled = points[:, order]
    tracks = track_rigid_props(shuffled, props)
    assert tracks.found["Stick"].all()
    truth = np.argsort(order)  # column c of `points` is column truth[c] of `shuffled`
    found_points = tracks.point_of_marker["Stick"]
    assert (found_points[:, [0, 1, 3]] == truth[[0, 1, 3]]).all()
    assert found_points[40, 2] == -1 and (np.delete(found_points[:, 2], 40) == truth[2]).all()
    # The hidden marker is where the found pose puts it.
    errors = np.linalg.norm(tracks.positions_mm["Stick"] - points[:, :4], axis=2)
    assert np.nanmax(errors) < 2.0 and np.isfinite(tracks.positions_mm["Stick"][40, 2]).all()
    free = np.all(np.isfinite(shuffled), axis=2) & ~tracks.taken
    track_point_props(shuffled, props, tracks, free, {"Puck": points[0, [4]]})
    followed = tracks.point_of_marker["Puck"][:, 0]
    assert (followed[:100] == truth[4]).all()  # through the shot
    assert (followed[100:] == -1).all()        # gone: nothing else is taken for it
    assert tracks.found["Puck"][:100].all() and not tracks.found["Puck"][100:].any()


def test_a_lone_marker_that_jumps_beyond_its_gate_is_lost_not_swapped() -> None:
    follower = PointFollower(np.zeros(3), gate_mm=50.0, coast_frames=2)
    far = np.array([[500.0, 0.0, 0.0], [0.0, 40.0, 0.0]])
    assert follower.step(far, np.array([True, True])) == 1
    assert follower.step(far, np.array([True, False])) == -1  # the point it had is taken
    away = np.array([[800.0, 0.0, 0.0]])
    assert [follower.step(away, np.array([True])) for _ in range(3)] == [-1, -1, -1]
    assert follower.lost and follower.step(np.array([[0.0, 40.0, 0.0]]), np.array([True])) == -1


def test_a_prop_with_no_shape_to_teach_is_followed_marker_by_marker() -> None:
    """Three markers in a line (no frame to teach) or never all seen at once: no rigid model."""
    line = np.zeros((5, 6, 3))
    line[:, :3, 0] = [0.0, 100.0, 200.0]
    line[:, 3:] = [[0.0, 50.0, 0.0], [80.0, 10.0, 0.0], [30.0, 90.0, 5.0]]
    line[:, 5] = np.nan
    line[0, 3:5] = np.nan
    owners = TrialOwners("", [], {"Rod": [0, 1, 2], "Toy": [3, 4, 5]}, ["a", "b", "c", "d", "e", "f"])
    rod, toy = teach_props(line, owners)
    assert rod.model is None and rod.taught_frame == 0
    assert toy.model is None and toy.taught_frame == 1
