"""The acceptance measure's own modules (../shared/eval: check_labelling, labelling, mocapdata),
imported for a test, or the test skipped where they (or ezc3d, which they read C3D with) are absent."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

EVAL = Path(__file__).resolve().parents[3] / "shared/eval"


def eval_modules():
    """(check_labelling, labelling, mocapdata); pytest.skip when ../shared/eval or ezc3d is missing."""
    if not (EVAL / "check_labelling.py").is_file():
        pytest.skip(f"{EVAL} not present")
    pytest.importorskip("ezc3d")
    sys.path.insert(0, str(EVAL))
    try:
        import check_labelling
        import labelling
        import mocapdata
    finally:
        sys.path.remove(str(EVAL))
    return check_labelling, labelling, mocapdata
