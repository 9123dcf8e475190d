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


# The network a test runs in, set up inside its private namespace:
#  - "loopback": lo only;
#  - "multicast-lo": lo only, with multicast routed on lo (every receiver joins on lo);
#  - "host": like a usual machine: lo as it comes (no multicast flag, no multicast route) and an
#    "eth0" (one end of a veth pair, 10.99.0.2/24) holding the default route, so that a receiver
#    joining a multicast group on "any interface" gets eth0, as it would on a laptop or desktop.
NETWORK_SETUP = {
    "loopback": "ip link set lo up",
    "multicast-lo": "ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo",
    "host": "ip link set lo up && ip link add eth0 type veth peer name eth1 && ip addr add 10.99.0.2/24 dev eth0"
            " && ip link set eth0 up && ip link set eth1 up && ip route add default via 10.99.0.1",
}


def run_in_network_namespace(script: str, *args, timeout: float = 120, network: str = "loopback",
                             result_prefix: str = "") -> dict:
    """Runs tests/python/<script> with `args` under `unshare -n` in the `network` of NETWORK_SETUP
    and returns the JSON it printed last (after `result_prefix`)."""
    assert shutil.which("unshare"), "needs util-linux unshare (and root) for a private network namespace"
    command = f"{NETWORK_SETUP[network]} && {sys.executable} {HERE / script} " + " ".join(str(a) for a in args)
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
