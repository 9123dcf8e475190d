"""MocapConfig <-> the plain dicts the MoCap panel sends and shows.

The panel edits a few fields live (arm/leg accuracy, head rotation, the marker distances); an
update names only what changed, e.g. ``{"arm_accuracy_mm": 25}``,
``{"left": {"elbow_wrist_mm": 260}}`` or ``{"head_rotation_deg": [0, 10, 0]}``. Unknown names
are refused with the list of known ones, so a typo never passes silently.
"""

from __future__ import annotations

import copy

from .. import _core


def config_to_dict(config: _core.MocapConfig) -> dict:
    """Every parameter of the C++ list (MocapConfig.parameters()) by its Python attribute; the
    nested ones (``left.elbow_wrist_mm``) as nested objects."""
    d: dict = {}
    for parameter in _core.MocapConfig.parameters():
        *parents, name = parameter["attribute"].split(".")
        node = d
        for parent in parents:
            node = node.setdefault(parent, {})
        node[name] = config.get(parameter["name"])
    return d


def _flatten(changes: dict) -> list[tuple[str, object]]:
    attributes = {p["attribute"] for p in _core.MocapConfig.parameters()}
    flat = []
    for name, value in changes.items():
        if isinstance(value, dict) and name not in attributes:
            flat += [(f"{name}.{field}", v) for field, v in value.items()]
        else:
            flat.append((name, value))
    return flat


def apply_changes(config: _core.MocapConfig, changes: dict) -> _core.MocapConfig:
    """A copy of `config` with `changes`; ValueError for unknown names or bad values."""
    attributes = {p["attribute"] for p in _core.MocapConfig.parameters()}
    flat = _flatten(changes)
    unknown = sorted(name for name, _ in flat if name not in attributes)
    if unknown:
        raise ValueError(f"unknown MoCap parameter(s) {', '.join(unknown)}: known are {', '.join(sorted(attributes))}")
    changed = copy.copy(config)  # a failed change leaves `config` as it was
    for name, value in flat:
        try:
            changed.set(name, value)
        except TypeError as error:
            raise ValueError(f"{error}, got {value!r}") from None
    problem = changed.validate()
    if problem:
        raise ValueError(problem)
    return changed

