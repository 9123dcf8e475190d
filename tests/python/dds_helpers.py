"""Shared by the DDS tests and the benchmark: a Cyclone DDS configuration that keeps the traffic on
loopback (unicast discovery to 127.0.0.1, no multicast), a private domain id, node processes."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import irmocap

REPO = Path(__file__).resolve().parents[2]

# Loopback only, no multicast: discovery by unicast to the participants on this host, so tests on a
# shared machine neither leave it nor need a network namespace.
LOOPBACK_CONFIG = (
    "<CycloneDDS><Domain id='any'><General><Interfaces><NetworkInterface name='lo'/></Interfaces>"
    "<AllowMulticast>false</AllowMulticast></General>"
    "<Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>40</MaxAutoParticipantIndex>"
    "<Peers><Peer address='127.0.0.1'/></Peers></Discovery></Domain></CycloneDDS>"
)


def dds_built() -> bool:
    return bool(irmocap.build_features()["dds"]["enabled"])


def private_domain() -> int:
    """A domain id of this test process's own (0..232; the pid spreads concurrent runs apart)."""
    return 100 + os.getpid() % 120


def use_loopback(monkeypatch) -> dict:
    """CYCLONEDDS_URI for this process (the solver) and the environment for node processes."""
    monkeypatch.setenv("CYCLONEDDS_URI", LOOPBACK_CONFIG)
    env = dict(os.environ)
    env["CYCLONEDDS_URI"] = LOOPBACK_CONFIG
    env["PYTHONPATH"] = str(Path(irmocap.__file__).resolve().parents[1]) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def start_node(env: dict, source: str, rig: Path, domain: int, cameras: list[str], *extra: str) -> subprocess.Popen:
    """`irmocap node` in its own process (output kept for the failure message)."""
    command = [sys.executable, "-c", "from irmocap.cli import main; main()", "node", "--source", source, "--rig", str(rig),
               "--domain", str(domain), "--cameras", ",".join(cameras), *extra]
    return subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
