"""The Plug-in-Gait marker set (Vicon's full-body set, 35 markers) on the thesis' suit.

Plug-in-Gait (PiG) carries what the thesis' suit carries and more (``../shared/data/real/README.md``):
a 4-marker head (the cap), a chest and a pelvis (two torso models, SYSTEM.md §10: a real torso
does not move rigidly), one marker per limb joint, two wrist markers (a band) and extra markers
that the limb search must ignore (finger, thigh, tibia, heel, ...).

:func:`teach_from_static` teaches the three models and the actor's ``MocapConfig`` from a static
trial (the subject standing still, labels known), the way a lab calibrates a subject.
:data:`LIMB_TRUTH` says which markers are the right answer for each limb joint.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ._core import LimbDistances, MocapConfig, RigidModel, SegmentTolerances, frame_from_markers, teach_model

HEAD = ("LFHD", "RFHD", "LBHD", "RBHD")
CHEST = ("C7", "T10", "CLAV", "STRN", "RBAK", "LSHO", "RSHO")
# The acromion markers ride on the shoulder girdle, not on the thorax: loose markers of the chest
# (they move 25-30 mm against it between the static pose and walking).
CHEST_LOOSE = ("LSHO", "RSHO")
PELVIS = ("LASI", "RASI", "LPSI", "RPSI")
MARKERS = (
    "LFHD RFHD LBHD RBHD C7 T10 CLAV STRN RBAK LSHO LELB LWRA LWRB LFIN RSHO RELB RWRA RWRB RFIN "
    "LASI RASI LPSI RPSI LTHI LKNE LTIB LANK LHEE LTOE RTHI RKNE RTIB RANK RHEE RTOE"
).split()

# The markers that are right for each limb joint (the wrist band has two).
LIMB_TRUTH: dict[str, tuple[str, ...]] = {
    "l_elbow": ("LELB",),
    "r_elbow": ("RELB",),
    "l_wrist": ("LWRA", "LWRB"),
    "r_wrist": ("RWRA", "RWRB"),
    "l_knee": ("LKNE",),
    "r_knee": ("RKNE",),
    "l_ankle": ("LANK",),
    "r_ankle": ("RANK",),
    "l_metatarsal": ("LTOE",),
    "r_metatarsal": ("RTOE",),
}
# Plug-in-Gait's own joint centres (model outputs, where a C3D has them), for the joint error.
JOINT_CENTRES: dict[str, str] = {
    "l_shoulder": "LCLO",
    "r_shoulder": "RCLO",
    "l_elbow": "LHUO",
    "r_elbow": "RHUO",
    "l_wrist": "LRAO",
    "r_wrist": "RRAO",
    "l_knee": "LFEO",
    "r_knee": "RFEO",
    "l_ankle": "LTIO",
    "r_ankle": "RTIO",
}

# Recognition tolerances for skin-mounted markers (mm): chest and pelvis markers move by up to
# ~15 mm against each other while walking (measured on the BTKData walking trial).
HEAD_TOLERANCE_MM = 5.0
TORSO_TOLERANCE_MM = 12.0
SHOULDER_SLACK_MM = 60.0
TORSO_MAX_TILT_DEG = 90.0


def _limb_distances(p: Mapping[str, np.ndarray], side: str) -> LimbDistances:
    s = side
    d = LimbDistances()
    dist = lambda a, b: float(np.linalg.norm(p[s + a] - p[s + b]))  # noqa: E731
    d.shoulder_elbow_mm = dist("SHO", "ELB")
    d.elbow_wrist_mm = 0.5 * (dist("ELB", "WRA") + dist("ELB", "WRB"))
    d.hip_knee_mm = dist("ASI", "KNE")
    d.knee_ankle_mm = dist("KNE", "ANK")
    d.ankle_foot_mm = dist("ANK", "TOE")
    d.wrist_band_mm = dist("WRA", "WRB")  # the wrist joint is the band's centre
    return d


def teach_from_static(
    labels: Sequence[str], points_mm: np.ndarray, up: Sequence[float] = (0.0, 0.0, 1.0), actor: str = "subject"
) -> tuple[list[RigidModel], MocapConfig]:
    """Models (head, chest, pelvis) and a MocapConfig from one frame of a labelled static trial.

    ``points_mm``: (N, 3) positions of ``labels`` (world mm, the subject upright, ``up`` = world up).
    Frames are H-Anim's (X to the subject's left, Y up, Z forward). Raises ValueError naming a
    missing or invalid marker.
    """
    points_mm = np.asarray(points_mm, dtype=float)
    index = {name: i for i, name in enumerate(labels)}
    missing = [m for m in MARKERS if m not in index]
    if missing:
        raise ValueError(f"the static trial lacks Plug-in-Gait markers {missing}; label them or use another trial")
    p = {name: points_mm[index[name]] for name in MARKERS}
    bad = [name for name, v in p.items() if not np.all(np.isfinite(v)) or not np.any(v)]
    if bad:
        raise ValueError(f"the static trial has no valid position for {bad}; use a frame where every marker is seen")
    up = np.asarray(up, dtype=float)

    def body_frame(origin: np.ndarray, left: np.ndarray, right: np.ndarray):
        # X towards the left, Y up: the third point lies above the origin.
        return frame_from_markers(origin, origin + (left - right), origin + 1000.0 * up)

    head_centre = np.mean([p[m] for m in HEAD], axis=0)
    head_rot, head_t = body_frame(
        head_centre, 0.5 * (p["LFHD"] + p["LBHD"]), 0.5 * (p["RFHD"] + p["RBHD"])
    )
    chest_rot, chest_t = body_frame(p["T10"], p["LSHO"], p["RSHO"])
    pelvis_origin = 0.5 * (p["LPSI"] + p["RPSI"])  # the sacrum: the central back marker above the hips
    pelvis_rot, pelvis_t = body_frame(pelvis_origin, p["LASI"], p["RASI"])
    models = [
        teach_model("head", np.array([p[m] for m in HEAD]), head_rot, head_t, list(HEAD), HEAD_TOLERANCE_MM,
                    max_tilt_deg=TORSO_MAX_TILT_DEG),
        teach_model("chest", np.array([p[m] for m in CHEST]), chest_rot, chest_t, list(CHEST), TORSO_TOLERANCE_MM,
                    max_tilt_deg=TORSO_MAX_TILT_DEG,
                    marker_slack_mm=[SHOULDER_SLACK_MM if m in CHEST_LOOSE else 0.0 for m in CHEST]),
        teach_model("pelvis", np.array([p[m] for m in PELVIS]), pelvis_rot, pelvis_t, list(PELVIS),
                    TORSO_TOLERANCE_MM, max_tilt_deg=TORSO_MAX_TILT_DEG),
    ]
    config = MocapConfig()
    config.actor = actor
    config.head_model = "head"
    config.chest_model = "chest"
    config.pelvis_model = "pelvis"
    config.left_shoulder_marker, config.right_shoulder_marker = "LSHO", "RSHO"
    config.left_hip_marker, config.right_hip_marker = "LASI", "RASI"
    config.left = _limb_distances(p, "L")
    config.right = _limb_distances(p, "R")
    # Markers beside joints: the hip (ASIS) and shoulder markers change their distance to the
    # next joint marker with flexion far more than the ankle or foot markers do.
    config.arm_accuracy_mm = 45.0
    config.leg_accuracy_mm = 45.0
    tolerances = SegmentTolerances()
    tolerances.elbow_wrist_mm = 30.0
    tolerances.knee_ankle_mm = 25.0  # keeps the heel marker (LHEE) out of the ankle's shell
    tolerances.ankle_foot_mm = 25.0
    tolerances.wrist_band_mm = 15.0  # WRA-WRB: 78 mm standing, 78-91 mm while walking
    config.segment_tolerance = tolerances
    config.ik_enabled = False  # the markers are the joints (SYSTEM.md §4); IK would move them
    problem = config.validate()
    if problem:
        raise ValueError(f"the static trial gives an invalid MoCap configuration: {problem}")
    return models, config
