"""The Plug-in-Gait marker set (Vicon's full-body set) on the thesis' suit.

Plug-in-Gait (PiG) carries what the thesis' suit carries and more (``../shared/data/real/README.md``):
a 4-marker head (the cap), a chest and a pelvis (two torso models, SYSTEM.md §10: a real torso
does not move rigidly), one marker per limb joint, two wrist markers (a band) and extra markers
that the limb search must ignore (finger, thigh, tibia, heel, ...).

The set itself is data: the built-in marker sets ``plug-in-gait`` (pelvis LASI RASI LPSI RPSI) and
``plug-in-gait-sacr`` (one SACR marker), see :class:`irmocap.MarkerSet`. :func:`teach_from_static`
chooses the variant from the labels and teaches the models and the actor's ``MocapConfig`` from
a static trial, the way a lab calibrates a subject. :data:`LIMB_TRUTH` says which markers are
the right answer for each limb joint.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ._core import MarkerSet, MocapConfig, RigidModel, teach_from_labelled_static

# The markers of the LPSI/RPSI variant (the BTKData trials), in their files' order.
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


def marker_set(labels: Sequence[str]) -> MarkerSet:
    """The Plug-in-Gait variant these labels fit (LPSI/RPSI or SACR); ValueError naming what each lacks."""
    return MarkerSet.choose("plug-in-gait", list(labels))


def teach_from_static(
    labels: Sequence[str], points_mm: np.ndarray, up: Sequence[float] | None = None, actor: str = "subject"
) -> tuple[list[RigidModel], MocapConfig]:
    """Models (head, chest, pelvis) and a MocapConfig from one frame of a labelled static trial.

    ``points_mm``: (N, 3) positions of ``labels`` (world mm, the subject upright; ``up`` = world up,
    None: from the static, feet to head).
    Frames are H-Anim's (X to the subject's left, Y up, Z forward). Raises ValueError naming a
    missing or invalid marker.
    """
    labels = list(labels)
    taught = teach_from_labelled_static(marker_set(labels), labels, np.asarray(points_mm, dtype=float),
                                        up=None if up is None else np.asarray(up, dtype=float), actor=actor)
    return taught["models"], taught["config"]
