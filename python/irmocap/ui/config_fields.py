"""MocapConfig <-> the plain dicts the MoCap panel sends and shows.

The panel edits a few fields live (arm/leg accuracy, head rotation, the marker distances); an
update names only what changed, e.g. ``{"arm_accuracy_mm": 25}``,
``{"left": {"elbow_wrist_mm": 260}}`` or ``{"head_rotation_deg": [0, 10, 0]}``. Unknown names
are refused with the list of known ones, so a typo never passes silently.
"""

from __future__ import annotations

from .. import _core

SCALARS = ("arm_accuracy_mm", "leg_accuracy_mm", "vest_filter_radius_mm", "history_depth", "history_factor",
           "ik_enabled", "tilt_max_deg", "vt10_fraction", "vl15_fraction", "spine_curve_mm", "prefer_continuity",
           "identity_gate_mm", "predict_frames", "actor")
VECTORS = ("head_offset_mm", "head_rotation_deg", "root_offset_mm", "world_up")
LIMB_FIELDS = ("shoulder_elbow_mm", "elbow_wrist_mm", "hip_knee_mm", "knee_ankle_mm", "ankle_foot_mm", "wrist_band_mm")
MAX_STEP_FIELDS = ("head_mm", "body_mm", "elbow_mm", "wrist_mm", "knee_mm", "ankle_mm", "foot_mm")


def config_to_dict(config: _core.MocapConfig) -> dict:
    d = {name: getattr(config, name) for name in SCALARS}
    d.update({name: [float(v) for v in getattr(config, name)] for name in VECTORS})
    for side in ("left", "right"):
        limb = getattr(config, side)
        d[side] = {f: getattr(limb, f) for f in LIMB_FIELDS}
    d["max_step"] = {f: getattr(config.max_step, f) for f in MAX_STEP_FIELDS}
    return d


def _number(name: str, value, integer: bool = False):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be a number, got {value!r}")
    return int(value) if integer else float(value)


def apply_changes(config: _core.MocapConfig, changes: dict) -> _core.MocapConfig:
    """A copy of `config` with `changes`; ValueError for unknown names or bad values."""
    known = set(SCALARS) | set(VECTORS) | {"left", "right", "max_step"}
    unknown = sorted(set(changes) - known)
    if unknown:
        raise ValueError(f"unknown MoCap parameter(s) {', '.join(unknown)}: known are {', '.join(sorted(known))}")
    for name, value in changes.items():
        if name in ("ik_enabled", "prefer_continuity"):
            if not isinstance(value, bool):
                raise ValueError(f"{name} must be true or false, got {value!r}")
            setattr(config, name, value)
        elif name == "actor":
            setattr(config, name, str(value))
        elif name in SCALARS:
            setattr(config, name, _number(name, value, integer=name in ("history_depth", "predict_frames")))
        elif name in VECTORS:
            if not isinstance(value, (list, tuple)) or len(value) != 3:
                raise ValueError(f"{name} needs three numbers (x, y, z), got {value!r}")
            setattr(config, name, [_number(name, v) for v in value])
        else:
            fields = LIMB_FIELDS if name in ("left", "right") else MAX_STEP_FIELDS
            if not isinstance(value, dict):
                raise ValueError(f"{name} needs an object of {', '.join(fields)}")
            target = getattr(config, name)  # a copy (pybind11 returns by value): set it back below
            for field, v in value.items():
                if field not in fields:
                    raise ValueError(f"unknown {name} field {field!r}: known are {', '.join(fields)}")
                setattr(target, field, _number(f"{name}.{field}", v))
            setattr(config, name, target)
    problem = config.validate()
    if problem:
        raise ValueError(problem)
    return config
