"""Built-in sample data: a real Plug-in-Gait walking trial and a capsule body proxy.

The trial is ``PiG_Motion-FlatFoot-One.c3d`` from BTKData (the Biomechanical-ToolKit
test data, BSD-3 licence, see ``irmocap/data/README.md``): an adult walking about 3 m,
recorded by a Vicon system at 100 Hz, 255 frames, 35 Plug-in-Gait markers, mm, Z up,
walking along +X.  Only the real markers are kept; Plug-in-Gait model outputs (segment
origins/axes, angles, forces, moments, powers, centre of mass) were dropped.

Only numpy is needed.  ``ezc3d`` is used by the tests alone, to compare with the C3D.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from typing import Any

import numpy as np

__all__ = [
    "WalkingTrial",
    "load_walking_trial",
    "body_proxy_capsules",
    "CAPSULE_NAMES",
    "CAPSULE_MARGIN_MM",
    "capsule_clearance",
    "segment_blocked",
    "trial_summary",
]

_NPZ_NAME = "walk_markers.npz"

#: Minimum distance (mm) every valid marker keeps from the surface of every capsule.
CAPSULE_MARGIN_MM: float = 8.0

#: Names of the capsules returned by :func:`body_proxy_capsules`, in order (axis K).
CAPSULE_NAMES: tuple[str, ...] = (
    "head",
    "thorax_left",
    "thorax_right",
    "abdomen",
    "pelvis",
    "upper_arm_left",
    "upper_arm_right",
    "forearm_left",
    "forearm_right",
    "thigh_left",
    "thigh_right",
    "shank_left",
    "shank_right",
)

# Upper bound of each capsule's radius (mm): roughly the real body's half thickness.
_MAX_RADIUS_MM: dict[str, float] = {
    "head": 95.0,
    "thorax_left": 110.0,
    "thorax_right": 110.0,
    "abdomen": 110.0,
    "pelvis": 110.0,
    "upper_arm_left": 50.0,
    "upper_arm_right": 50.0,
    "forearm_left": 40.0,
    "forearm_right": 40.0,
    "thigh_left": 75.0,
    "thigh_right": 75.0,
    "shank_left": 55.0,
    "shank_right": 55.0,
}

# Markers each capsule's axis is built from: if one is NaN in a frame the capsule is
# switched off (radius 0) in that frame.
_NEEDED: dict[str, tuple[str, ...]] = {
    "head": ("LFHD", "RFHD", "LBHD", "RBHD", "C7", "CLAV"),
    "thorax_left": ("C7", "CLAV", "T10", "STRN", "LSHO", "RSHO"),
    "thorax_right": ("C7", "CLAV", "T10", "STRN", "LSHO", "RSHO"),
    "abdomen": ("C7", "CLAV", "T10", "STRN", "LASI", "RASI", "LPSI", "RPSI"),
    "pelvis": ("LASI", "RASI", "LPSI", "RPSI"),
    "upper_arm_left": ("C7", "CLAV", "T10", "STRN", "LSHO", "RSHO", "LELB"),
    "upper_arm_right": ("C7", "CLAV", "T10", "STRN", "LSHO", "RSHO", "RELB"),
    "forearm_left": ("C7", "CLAV", "T10", "STRN", "LSHO", "RSHO", "LELB", "LWRA", "LWRB"),
    "forearm_right": ("C7", "CLAV", "T10", "STRN", "LSHO", "RSHO", "RELB", "RWRA", "RWRB"),
    "thigh_left": ("LASI", "RASI", "LPSI", "RPSI", "LKNE"),
    "thigh_right": ("LASI", "RASI", "LPSI", "RPSI", "RKNE"),
    "shank_left": ("LASI", "RASI", "LPSI", "RPSI", "LKNE", "LANK"),
    "shank_right": ("LASI", "RASI", "LPSI", "RPSI", "RKNE", "RANK"),
}


@dataclass(frozen=True)
class WalkingTrial:
    """A marker trajectory set.

    Attributes:
        positions_mm: (frames, markers, 3) float32 marker positions in mm, lab frame
            (X = walking direction, Y = left, Z = up), NaN where the sample is invalid.
        labels: marker labels, one per column of ``positions_mm``.
        rate_hz: frame rate in Hz.
        source: where the data came from.
    """

    positions_mm: np.ndarray
    labels: list[str]
    rate_hz: float
    source: str = ""

    @property
    def n_frames(self) -> int:
        """Number of frames."""
        return int(self.positions_mm.shape[0])

    def marker(self, label: str) -> np.ndarray:
        """(frames, 3) trajectory of the marker called ``label``."""
        return self.positions_mm[:, self.labels.index(label), :]


def load_walking_trial() -> WalkingTrial:
    """Load the built-in walking trial (package resource ``irmocap.data/walk_markers.npz``).

    Returns:
        The trial: 255 frames at 100 Hz of the 35 Plug-in-Gait markers, in mm.
    """
    ref = resources.files("irmocap.data").joinpath(_NPZ_NAME)
    with ref.open("rb") as fh, np.load(fh, allow_pickle=False) as npz:
        positions = np.asarray(npz["positions_mm"], dtype=np.float32)
        labels = [str(s) for s in npz["labels"]]
        rate = float(npz["rate_hz"])
        source = str(npz["source"])
    return WalkingTrial(positions_mm=positions, labels=labels, rate_hz=rate, source=source)


# ----------------------------------------------------------------------------- geometry


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return v / n


def _orthogonalise(v: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Unit vector of the part of ``v`` perpendicular to the unit vector ``axis``."""
    return _unit(v - np.sum(v * axis, axis=-1, keepdims=True) * axis)


def _point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points ``p`` to segments ``a``-``b`` (broadcast over leading axes)."""
    ab = b - a
    denom = np.sum(ab * ab, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(denom > 0, np.sum((p - a) * ab, axis=-1) / denom, 0.0)
    t = np.clip(t, 0.0, 1.0)
    closest = a + t[..., None] * ab
    return np.linalg.norm(p - closest, axis=-1)


def _segment_segment_distance(
    p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray
) -> np.ndarray:
    """Distance between segments p1-q1 and p2-q2 (broadcast over leading axes).

    Closest points of two segments (Ericson, Real-Time Collision Detection, 5.1.9).
    """
    p1, q1, p2, q2 = np.broadcast_arrays(*(np.asarray(x, dtype=np.float64) for x in (p1, q1, p2, q2)))
    d1 = q1 - p1
    d2 = q2 - p2
    r = p1 - p2
    a = np.sum(d1 * d1, axis=-1)
    e = np.sum(d2 * d2, axis=-1)
    f = np.sum(d2 * r, axis=-1)
    c = np.sum(d1 * r, axis=-1)
    b = np.sum(d1 * d2, axis=-1)
    eps = 1e-12
    denom = a * e - b * b
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.where(denom > eps, np.clip((b * f - c * e) / denom, 0.0, 1.0), 0.0)
        s = np.where(a <= eps, 0.0, s)
        t = np.where(e > eps, (b * s + f) / e, 0.0)
        # t outside [0, 1]: clamp it and recompute s.
        s_lo = np.where(a > eps, np.clip(-c / a, 0.0, 1.0), 0.0)
        s_hi = np.where(a > eps, np.clip((b - c) / a, 0.0, 1.0), 0.0)
    s = np.where(t < 0.0, s_lo, np.where(t > 1.0, s_hi, s))
    t = np.clip(t, 0.0, 1.0)
    c1 = p1 + s[..., None] * d1
    c2 = p2 + t[..., None] * d2
    return np.linalg.norm(c1 - c2, axis=-1)


def capsule_clearance(points: np.ndarray, capsules: np.ndarray) -> np.ndarray:
    """Signed distance of points to the surfaces of capsules (negative = inside).

    Args:
        points: (..., M, 3) points in mm.
        capsules: (..., K, 7) capsules ``[p0 xyz, p1 xyz, radius]`` with the same
            leading axes as ``points`` (e.g. one frame each).

    Returns:
        (..., M, K) distance from each point to each capsule surface, mm.  Capsules with
        radius 0 (switched off) and NaN points give ``+inf``.
    """
    pts = np.asarray(points, dtype=np.float64)[..., :, None, :]
    caps = np.asarray(capsules, dtype=np.float64)[..., None, :, :]
    d = _point_segment_distance(pts, caps[..., 0:3], caps[..., 3:6]) - caps[..., 6]
    off = (caps[..., 6] <= 0.0) | ~np.isfinite(d)
    return np.where(off, np.inf, d)


def segment_blocked(start: np.ndarray, end: np.ndarray, capsules: np.ndarray) -> bool:
    """Whether the straight segment ``start``-``end`` passes through any capsule.

    This is the occlusion test a camera simulator needs: ``start`` is the camera centre,
    ``end`` a marker; the marker is hidden when the segment enters a capsule.  Capsules
    with radius 0 are ignored.

    Args:
        start: (3,) point in mm.
        end: (3,) point in mm.
        capsules: (K, 7) capsules of one frame.
    """
    caps = np.asarray(capsules, dtype=np.float64)
    on = caps[:, 6] > 0.0
    if not np.any(on):
        return False
    caps = caps[on]
    d = _segment_segment_distance(
        np.asarray(start, dtype=np.float64), np.asarray(end, dtype=np.float64), caps[:, 0:3], caps[:, 3:6]
    )
    return bool(np.any(d < caps[:, 6]))


# ------------------------------------------------------------------------ body proxy


def _capsule_axes(get: Any) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Axis end points (each (F, 3)) of every capsule from marker trajectories."""
    # Pelvis frame: x forward (PSIS -> ASIS), y left (RASI -> LASI), z up.
    lasi, rasi, lpsi, rpsi = get("LASI"), get("RASI"), get("LPSI"), get("RPSI")
    masis = 0.5 * (lasi + rasi)
    mpsis = 0.5 * (lpsi + rpsi)
    p_left = _unit(lasi - rasi)
    p_fwd = _orthogonalise(masis - mpsis, p_left)
    p_up = np.cross(p_fwd, p_left)
    width = np.linalg.norm(lasi - rasi, axis=-1, keepdims=True)
    pelvis_centre = 0.25 * (lasi + rasi + lpsi + rpsi)

    # Hip joint centres (Bell et al. 1990 regression on the inter-ASIS width).
    def hjc(side: float) -> np.ndarray:
        return masis + width * (-0.19 * p_fwd + side * 0.36 * p_left - 0.30 * p_up)

    # Knee / ankle joint centres: lateral epicondyle / malleolus marker moved medially.
    def kjc(side: float, knee: np.ndarray) -> np.ndarray:
        return knee - side * 50.0 * p_left

    def ajc(side: float, ankle: np.ndarray) -> np.ndarray:
        return ankle - side * 38.0 * p_left

    # Thorax frame: z up (T10/STRN -> C7/CLAV), y left (RSHO -> LSHO), x forward.
    c7, clav, t10, strn = get("C7"), get("CLAV"), get("T10"), get("STRN")
    lsho, rsho = get("LSHO"), get("RSHO")
    t_top = 0.5 * (c7 + clav)
    t_bot = 0.5 * (t10 + strn)
    t_up = _unit(t_top - t_bot)
    t_left = _orthogonalise(lsho - rsho, t_up)
    sho_half = 0.5 * np.sum((lsho - rsho) * t_left, axis=-1, keepdims=True)

    def sjc(side: float, sho: np.ndarray) -> np.ndarray:
        return sho - 50.0 * t_up - side * 10.0 * t_left

    def ejc(side: float, elb: np.ndarray) -> np.ndarray:
        return elb - side * 40.0 * t_left

    def wjc(wra: np.ndarray, wrb: np.ndarray) -> np.ndarray:
        return 0.5 * (wra + wrb)

    head_centre = 0.25 * (get("LFHD") + get("RFHD") + get("LBHD") + get("RBHD"))

    axes: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    axes["head"] = (head_centre, head_centre + 0.35 * (t_top - head_centre))
    lat = 0.45 * sho_half * t_left
    top = t_top - 40.0 * t_up
    axes["thorax_left"] = (top + lat, t_bot + lat)
    axes["thorax_right"] = (top - lat, t_bot - lat)
    pel_c = pelvis_centre - 0.15 * width * p_up
    axes["abdomen"] = (t_bot, pelvis_centre + 0.1 * width * p_up)
    axes["pelvis"] = (pel_c + 0.28 * width * p_left, pel_c - 0.28 * width * p_left)
    for side, s in ((1.0, "L"), (-1.0, "R")):
        name = "left" if side > 0 else "right"
        sh = sjc(side, get(s + "SHO"))
        el = ejc(side, get(s + "ELB"))
        wr = wjc(get(s + "WRA"), get(s + "WRB"))
        axes["upper_arm_" + name] = (sh, el)
        axes["forearm_" + name] = (el, el + 0.8 * (wr - el))
        hip = hjc(side)
        kn = kjc(side, get(s + "KNE"))
        an = ajc(side, get(s + "ANK"))
        axes["thigh_" + name] = (hip, kn)
        axes["shank_" + name] = (kn, an)
    return axes


def body_proxy_capsules(
    positions_mm: np.ndarray,
    labels: list[str] | tuple[str, ...],
    margin_mm: float = CAPSULE_MARGIN_MM,
) -> np.ndarray:
    """Capsules approximating the body in every frame, for marker self-occlusion tests.

    Thirteen capsules (names in :data:`CAPSULE_NAMES`): head, two thorax capsules (left
    and right half of the chest), abdomen, pelvis (lying left-right), and per side upper
    arm, forearm, thigh and shank.  A marker is occluded for a camera when the segment
    from the camera centre to the marker enters a capsule (:func:`segment_blocked`).

    Axes run through estimated joint centres inside the body, never through markers:

    * pelvis frame from LASI/RASI/LPSI/RPSI; hip joint centres by the Bell regression
      (mid-ASIS + W * (-0.19 forward, +-0.36 lateral, -0.30 up), W = inter-ASIS width);
      knee/ankle centres = LKNE/LANK moved 50/38 mm medially along the pelvis left axis;
    * thorax frame from C7/CLAV (top), T10/STRN (bottom) and LSHO/RSHO (left); shoulder
      centre = LSHO 50 mm down (and 10 mm medial), elbow centre = LELB 40 mm medial,
      wrist centre = mid(LWRA, LWRB); the forearm capsule stops at 80 % of elbow->wrist;
    * head: from the centre of the four head markers 35 % of the way to mid(C7, CLAV);
      thorax halves: mid(C7,CLAV) 40 mm down to mid(T10,STRN), shifted +-0.45 of the half
      shoulder width sideways; abdomen: mid(T10,STRN) to the pelvis centre; pelvis: the
      centre of the four pelvis markers lowered 0.15 W, +-0.28 W along the left axis.

    Radius rule (per capsule k, per frame f)::

        clearance[f, k] = min over valid markers m of dist(marker m, axis segment k)
        nominal[k]      = min(MAX_RADIUS[k], 10th percentile over frames of clearance[:, k]
                              - margin)
        radius[f, k]    = max(0, min(nominal[k], clearance[f, k] - margin))

    so the body shape is constant except in the few frames where a marker (of any
    segment, e.g. a swinging hand near the thigh) would come closer than ``margin_mm``
    to the surface; there the capsule shrinks just for that frame.  Hence every valid
    marker lies at least ``margin_mm`` (default 8 mm) outside every capsule in every
    frame, and markers are never hidden by their own segment when seen from outside.
    A capsule one of whose needed markers is NaN in a frame gets radius 0 and end
    points 0 in that frame (ignore it).

    Args:
        positions_mm: (frames, markers, 3) or (markers, 3) marker positions, mm.
        labels: marker labels (must include the 35 Plug-in-Gait markers used above; SACR may
            stand for LPSI and RPSI).
        margin_mm: minimum marker-to-surface distance.

    Returns:
        (frames, 13, 7) float64: ``[p0 x, p0 y, p0 z, p1 x, p1 y, p1 z, radius]``, mm;
        (13, 7) if ``positions_mm`` was a single (markers, 3) frame.
    """
    pos = np.asarray(positions_mm, dtype=np.float64)
    single = pos.ndim == 2
    if single:
        pos = pos[None]
    if pos.ndim != 3 or pos.shape[2] != 3 or pos.shape[1] != len(labels):
        raise ValueError(f"positions_mm must be (frames, {len(labels)}, 3), got {pos.shape}")
    index = {str(l): i for i, l in enumerate(labels)}
    if "SACR" in index:  # a one-marker back of the pelvis (Plug-in-Gait's SACR variant) stands for both PSIS
        index.setdefault("LPSI", index["SACR"])
        index.setdefault("RPSI", index["SACR"])
    missing = sorted({m for need in _NEEDED.values() for m in need} - set(index))
    if missing:
        raise ValueError(f"markers missing for the body proxy: {missing}")

    def get(label: str) -> np.ndarray:
        return pos[:, index[label], :]

    with np.errstate(invalid="ignore", divide="ignore"):
        axes = _capsule_axes(get)
    n_frames = pos.shape[0]
    n_caps = len(CAPSULE_NAMES)
    out = np.zeros((n_frames, n_caps, 7), dtype=np.float64)
    valid_marker = np.all(np.isfinite(pos), axis=-1)  # (F, M)
    for k, name in enumerate(CAPSULE_NAMES):
        p0, p1 = axes[name]
        ok = np.all([valid_marker[:, index[m]] for m in _NEEDED[name]], axis=0)
        ok &= np.all(np.isfinite(p0), axis=-1) & np.all(np.isfinite(p1), axis=-1)
        dist = _point_segment_distance(pos, p0[:, None, :], p1[:, None, :])  # (F, M)
        dist = np.where(valid_marker, dist, np.inf)
        clearance = dist.min(axis=1)  # (F,)
        usable = ok & np.isfinite(clearance)
        if np.any(usable):
            typical = float(np.percentile(clearance[usable], 10.0)) - margin_mm
        else:
            typical = 0.0
        nominal = min(_MAX_RADIUS_MM[name], typical)
        radius = np.clip(np.minimum(nominal, clearance - margin_mm), 0.0, None)
        radius = np.where(usable, radius, 0.0)
        out[:, k, 0:3] = np.where(usable[:, None], p0, 0.0)
        out[:, k, 3:6] = np.where(usable[:, None], p1, 0.0)
        out[:, k, 6] = radius
    return out[0] if single else out


# -------------------------------------------------------------------------- summary


def trial_summary(trial: WalkingTrial) -> dict[str, Any]:
    """Extents and directions of a walking trial.

    Returns a dict with:

    * ``n_frames``, ``n_markers``, ``rate_hz``, ``duration_s``;
    * ``min_mm``, ``max_mm``: (3,) per-axis min/max over all valid marker samples;
    * ``walking_direction``: (3,) unit vector of the pelvis-marker centroid's motion
      (least-squares line fit over time, sign from first to last frame);
    * ``walking_distance_mm``, ``walking_speed_mm_s``: centroid path, first->last frame;
    * ``facing_direction``: (3,) unit vector, mean over frames of PSIS midpoint ->
      ASIS midpoint;
    * ``vertical_axis``: (3,) unit lab axis (+-X/Y/Z) along which head markers are
      highest above foot markers, and ``vertical_axis_name`` such as ``"+Z"``;
    * ``marker_height_mm``: dict label -> (min, max) along the vertical axis.
    """
    pos = np.asarray(trial.positions_mm, dtype=np.float64)
    labels = list(trial.labels)
    idx = {l: i for i, l in enumerate(labels)}

    def get(label: str) -> np.ndarray:
        return pos[:, idx[label], :]

    flat = pos.reshape(-1, 3)
    lo = np.nanmin(flat, axis=0)
    hi = np.nanmax(flat, axis=0)

    pelvis = np.stack([get(m) for m in ("LASI", "RASI", "LPSI", "RPSI")], axis=1)
    centroid = np.nanmean(pelvis, axis=1)  # (F, 3)
    good = np.all(np.isfinite(centroid), axis=1)
    c = centroid[good]
    t = np.arange(pos.shape[0], dtype=np.float64)[good]
    t_c = t - t.mean()
    slope = (t_c[:, None] * (c - c.mean(axis=0))).sum(axis=0) / np.sum(t_c * t_c)
    walk = slope / np.linalg.norm(slope)
    distance = float(np.linalg.norm(c[-1] - c[0]))
    duration = (t[-1] - t[0]) / trial.rate_hz

    fwd = 0.5 * (get("LASI") + get("RASI")) - 0.5 * (get("LPSI") + get("RPSI"))
    fwd = fwd[np.all(np.isfinite(fwd), axis=1)]
    fwd = _unit(fwd).mean(axis=0)
    facing = fwd / np.linalg.norm(fwd)

    head = np.nanmean(np.stack([get(m) for m in ("LFHD", "RFHD", "LBHD", "RBHD")], axis=1), axis=(0, 1))
    feet = np.nanmean(np.stack([get(m) for m in ("LHEE", "RHEE", "LTOE", "RTOE")], axis=1), axis=(0, 1))
    diff = head - feet
    ax = int(np.argmax(np.abs(diff)))
    vertical = np.zeros(3)
    vertical[ax] = np.sign(diff[ax])
    name = ("+" if diff[ax] > 0 else "-") + "XYZ"[ax]
    heights = pos @ vertical
    marker_height = {
        l: (float(np.nanmin(heights[:, i])), float(np.nanmax(heights[:, i]))) for i, l in enumerate(labels)
    }

    return {
        "n_frames": int(pos.shape[0]),
        "n_markers": len(labels),
        "rate_hz": float(trial.rate_hz),
        "duration_s": float(pos.shape[0] / trial.rate_hz),
        "min_mm": lo,
        "max_mm": hi,
        "walking_direction": walk,
        "walking_distance_mm": distance,
        "walking_speed_mm_s": float(distance / duration) if duration > 0 else 0.0,
        "facing_direction": facing,
        "vertical_axis": vertical,
        "vertical_axis_name": name,
        "marker_height_mm": marker_height,
    }
