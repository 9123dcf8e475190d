"""Helpers of the streaming tests: run a script inside a private network namespace, read its
JSON result, and quaternion -> matrix for comparing rotations."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def run_in_network_namespace(script: str, *args, timeout: float = 120, multicast: bool = False,
                             result_prefix: str = "") -> dict:
    """Runs tests/python/<script> with `args` under `unshare -n` (loopback only; with `multicast`,
    multicast routed on lo) and returns the JSON it printed last (after `result_prefix`)."""
    assert shutil.which("unshare"), "needs util-linux unshare (and root) for a private network namespace"
    setup = "ip link set lo up"
    if multicast:
        setup += " && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo"
    command = f"{setup} && {sys.executable} {HERE / script} " + " ".join(str(a) for a in args)
    run = subprocess.run(["unshare", "-n", "sh", "-c", command], capture_output=True, text=True, timeout=timeout)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-3000:]
    lines = [line for line in run.stdout.splitlines() if line.startswith(result_prefix) and line.strip()]
    assert lines, run.stdout[-2000:] + run.stderr[-2000:]
    return json.loads(lines[-1][len(result_prefix):])


def quaternion_matrix(w, x, y, z) -> np.ndarray:
    """Unit quaternion (w, x, y, z) -> 3x3 rotation."""
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
