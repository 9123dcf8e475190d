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


DOMAINS_PER_PROCESS = 10  # private_domain() + 0..9
_claimed: list = []


def private_domain() -> int:
    """The first of DOMAINS_PER_PROCESS domain ids (0..232) no other test process on this machine uses
    while this one runs: each block is claimed with an exclusive lock on a file in the temporary folder,
    which the system lets go when the process ends (concurrent test runs would otherwise see each other's
    camera nodes on a shared domain)."""
    if not _claimed:
        import fcntl
        import tempfile

        folder = Path(tempfile.gettempdir()) / "irmocap-dds-domains"
        folder.mkdir(exist_ok=True)
        for block in range(1, 23):  # domains 10..229 (0, the default, is left to other software)
            try:
                handle = open(folder / f"block-{block}.lock", "w")
            except OSError:
                continue
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                handle.close()
                continue
            _claimed.extend([handle, block * DOMAINS_PER_PROCESS])  # the handle keeps the lock
            break
        else:
            raise RuntimeError("every DDS domain block is claimed by other test processes on this machine")
    return _claimed[1]


def use_loopback(monkeypatch) -> dict:
    """CYCLONEDDS_URI for this process (the solver) and the environment for node processes."""
    monkeypatch.setenv("CYCLONEDDS_URI", LOOPBACK_CONFIG)
    return node_env(LOOPBACK_CONFIG)


def node_env(cyclonedds_uri: str | None = None) -> dict:
    """The environment for node processes: this irmocap, and CYCLONEDDS_URI (none: Cyclone's defaults)."""
    env = dict(os.environ)
    env.pop("CYCLONEDDS_URI", None)
    if cyclonedds_uri is not None:
        env["CYCLONEDDS_URI"] = cyclonedds_uri
    env["PYTHONPATH"] = str(Path(irmocap.__file__).resolve().parents[1]) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def start_node(env: dict, source: str, rig: Path, domain: int, cameras: list[str], *extra: str) -> subprocess.Popen:
    """`irmocap node` in its own process (output kept for the failure message)."""
    command = [sys.executable, "-c", "from irmocap.cli import main; main()", "node", "--source", source, "--rig", str(rig),
               "--domain", str(domain), "--cameras", ",".join(cameras), *extra]
    return subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


# A private network namespace (`unshare -rn`: a user namespace too, so no root needed) whose only
# interface is loopback with multicast on and a route for the multicast range: Cyclone DDS runs with
# its default configuration (multicast discovery and data), and no packet can leave the namespace.
PRIVATE_NETWORK_ENV = "IRMOCAP_TEST_PRIVATE_NETWORK"
_NETWORK_SETUP = "ip link set lo up multicast on && ip route add 224.0.0.0/4 dev lo"
_unshare_refusal: list[str] = []


def _unshare_refused() -> str:
    """Why `unshare -rn` cannot make a namespace with multicast on loopback here ('' when it can)."""
    if not _unshare_refusal:
        try:
            probe = subprocess.run(["unshare", "-rn", "sh", "-c", _NETWORK_SETUP], capture_output=True, text=True,
                                   timeout=20)
            reason = "" if probe.returncode == 0 else (probe.stderr.strip() or f"exit code {probe.returncode}")
        except (OSError, subprocess.TimeoutExpired) as error:
            reason = str(error)
        _unshare_refusal.append(reason)
    return _unshare_refusal[0]


def in_private_network(request, monkeypatch, timeout_s: float = 240.0) -> bool:
    """Run the calling test inside a private network namespace with multicast on loopback.

    Outside the namespace this re-runs the same test (its node id) in a pytest inside `unshare -rn`,
    fails with that run's output if it did not pass, and returns False: the caller returns. Inside it
    returns True: the caller runs its body there, with Cyclone DDS' default configuration (no
    CYCLONEDDS_URI). Skips when this machine does not allow the namespace (user namespaces off)."""
    if os.environ.get(PRIVATE_NETWORK_ENV) == "1":
        monkeypatch.delenv("CYCLONEDDS_URI", raising=False)
        return True
    import pytest

    refused = _unshare_refused()
    if refused:
        pytest.skip(f"`unshare -rn` cannot make a network namespace on this machine ({refused}): this test needs a private "
                    "network namespace with multicast on loopback")
    env = dict(os.environ)
    env[PRIVATE_NETWORK_ENV] = "1"
    env.pop("CYCLONEDDS_URI", None)
    env["PYTHONPATH"] = str(Path(irmocap.__file__).resolve().parents[1]) + os.pathsep + env.get("PYTHONPATH", "")
    inner = f"{_NETWORK_SETUP} && exec \"$0\" -m pytest -q -p no:cacheprovider \"$1\""
    command = ["unshare", "-rn", "sh", "-c", inner, sys.executable, request.node.nodeid]
    run = subprocess.run(command, cwd=request.config.rootpath, env=env, capture_output=True, text=True,
                         timeout=timeout_s)
    last = run.stdout.strip().splitlines()[-1] if run.stdout.strip() else ""
    if run.returncode == 0 and " skipped" in last and " passed" not in last:
        pytest.skip(f"skipped in the private network namespace: {run.stdout}")
    assert run.returncode == 0 and " passed" in last, f"in the private network namespace (exit code {run.returncode}):\n{run.stdout}\n{run.stderr}"
    return False


def multicast_trace(tmp_path: Path) -> tuple[str, Path]:
    """A CYCLONEDDS_URI that only adds a configuration trace (everything else stays Cyclone's
    default), and the trace file, which tells whether multicast was in use."""
    trace = tmp_path / "cyclonedds-config.log"
    return f"<Tracing><Category>config</Category><OutputFile>{trace}</OutputFile></Tracing>", trace


def uses_multicast(trace: Path) -> bool:
    text = trace.read_text(errors="replace") if trace.exists() else ""
    return "presumed robust multicast support" in text and "disabling multicast" not in text


def sets_dropped_by_node(output: str) -> int:
    """The frame sets a node's paced source dropped, from its closing table: a paced source is a camera
    that does not wait, and on a starved machine it loses frames as one would (and says so)."""
    import re

    found = re.search(r"frame sets the source dropped\D*(\d+)", output)
    assert found, f"no dropped-sets row in the node's output: {output}"
    return int(found.group(1))
