"""The skeleton's bones as joint index pairs (H-Anim order of irmocap.JOINT_NAMES): for whoever
draws a skeleton from Skeleton.positions_mm (the studio's views, the Rerun recording)."""

from __future__ import annotations

import numpy as np

from . import _core

# BONE_CHILD[k] -> BONE_PARENT[k] is bone k: every joint with a parent.
BONE_CHILD, BONE_PARENT = (np.asarray(v, dtype=int) for v in zip(*[
    (j, _core.JOINT_NAMES.index(p)) for j, p in enumerate(_core.JOINT_PARENTS) if p is not None]))
