"""Real-time scheduling of the time-critical threads (issue 18's latency, util/realtime.h): with a
priority, a camera node's detect-and-publish loop and its source's thread, and the solver's pipeline
and source threads, run under SCHED_FIFO at that priority (read back from the kernel, thread by
thread); every other thread keeps the normal scheduler, and the node's thread gets it back when the
node ends. When the OS refuses (RLIMIT_RTPRIO 0, and `setpriv` dropping CAP_SYS_NICE and CAP_IPC_LOCK
when the tests run as root), one warning says what to do and the work goes on. Priorities outside 1-99
are refused (exit 2)."""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import irmocap
from irmocap import _core, simulate
from irmocap.cli import main

from dds_helpers import LOOPBACK_CONFIG, dds_built, node_env, private_domain, use_loopback

SYNTHETIC = "synthetic:cameras=2,width=160,height=120,fps=100,frames={frames}"


def realtime_allowed() -> bool:
    return subprocess.run(["chrt", "-f", "1", "true"], capture_output=True).returncode == 0


needs_realtime = pytest.mark.skipif(not realtime_allowed(), reason="this user may not use SCHED_FIFO (chrt -f 1 fails)")
needs_dds = pytest.mark.skipif(not dds_built(), reason="built without Cyclone DDS (IRMOCAP_WITH_DDS=OFF)")


def policy(tid: int) -> tuple[int, int]:
    """The kernel's scheduling policy and real-time priority of one thread (0: the calling thread)."""
    return os.sched_getscheduler(tid), os.sched_getparam(tid).sched_priority


def threads_by_name() -> dict[str, list[int]]:
    out: dict[str, list[int]] = {}
    for task in Path("/proc/self/task").iterdir():
        try:
            out.setdefault((task / "comm").read_text().strip(), []).append(int(task.name))
        except (OSError, ValueError):
            continue  # a thread that just ended
    return out


@needs_realtime
@pytest.mark.parametrize("priority", [0, 7])
def test_the_session_runs_its_pipeline_and_source_threads_under_sched_fifo(priority: int) -> None:
    seen: dict = {}
    with irmocap.Session(source=SYNTHETIC.format(frames=20), realtime_priority=priority) as s:
        for k, _ in enumerate(s):
            if k == 3:
                names = threads_by_name()
                seen = {name: [policy(t) for t in names.get(name, [])] for name in ("irm-pipeline", "irm-source")}
                seen["fifo"] = sorted(name for name, tids in names.items()
                                      if any(policy(t)[0] == os.SCHED_FIFO for t in tids))
                seen["this thread"] = policy(0)
    expected = (os.SCHED_FIFO, priority) if priority else (os.SCHED_OTHER, 0)
    assert seen["irm-pipeline"] == [expected]
    assert seen["irm-source"] == [expected]
    assert seen["fifo"] == (["irm-pipeline", "irm-source"] if priority else [])  # nothing else
    assert seen["this thread"] == (os.SCHED_OTHER, 0)


@needs_realtime
@needs_dds
def test_a_camera_node_runs_its_loop_and_its_source_under_sched_fifo(monkeypatch, tmp_path) -> None:
    use_loopback(monkeypatch)
    rig = tmp_path / "rig.toml"
    simulate.thesis_rig(2, width=160, height=120, focal_px=155.0).save(str(rig))
    probes: list = []

    def keep_going() -> bool:  # called on the node's own thread, every 50 ms
        names = threads_by_name()
        probes.append((policy(0), [policy(t) for t in names.get("irm-source", [])]))
        return len(probes) < 3

    result: dict = {}

    def run() -> None:
        result["before"] = policy(0)
        result["stats"] = _core.run_camera_node(SYNTHETIC.format(frames=2000), str(rig), private_domain(), paced=True,
                                                keep_going=keep_going, realtime_priority=9)
        result["after"] = policy(0)

    thread = threading.Thread(target=run)
    thread.start()
    thread.join(60)
    assert result["before"] == (os.SCHED_OTHER, 0)
    assert probes and all(loop == (os.SCHED_FIFO, 9) and source == [(os.SCHED_FIFO, 9)] for loop, source in probes)
    assert result["stats"]["sets"] > 0
    assert result["after"] == (os.SCHED_OTHER, 0)  # the caller's thread back to the normal scheduler


def run_refused(command: list[str]) -> subprocess.CompletedProcess:
    """`command` as a process the OS refuses SCHED_FIFO and mlockall: RLIMIT_RTPRIO 0, and when the tests
    run as root, without CAP_SYS_NICE and CAP_IPC_LOCK (still root otherwise: another user could not
    read a checkout in a private temporary folder, as CI's clone is)."""
    def lower_limit() -> None:
        resource.setrlimit(resource.RLIMIT_RTPRIO, (0, 0))

    if os.geteuid() == 0:
        command = ["setpriv", "--bounding-set=-sys_nice,-ipc_lock", "--inh-caps=-sys_nice,-ipc_lock", *command]
    return subprocess.run(command, env=node_env(LOOPBACK_CONFIG), capture_output=True, text=True, timeout=120,
                          preexec_fn=lower_limit)


def test_a_refusal_is_one_warning_and_the_solver_and_the_node_go_on() -> None:
    probe = run_refused(["chrt", "-f", "1", "true"])
    if probe.returncode == 0:
        pytest.skip("this user may use SCHED_FIFO even with RLIMIT_RTPRIO 0 (CAP_SYS_NICE)")
    with tempfile.TemporaryDirectory(prefix="irmocap_realtime_") as folder:  # (pytest's tmp_path: root's only)
        os.chmod(folder, 0o755)
        refused_runs(Path(folder) / "take")


def refused_runs(take: Path) -> None:
    rig = simulate.thesis_rig(2, width=160, height=120, focal_px=155.0)
    markers = np.array([[[0.0, 0.0, 1000.0], [100.0, 50.0, 1100.0]]] * 12)
    irmocap.render_session(take, rig, markers, 100.0)
    cli = [sys.executable, "-c", "from irmocap.cli import main; main()"]
    replay = run_refused([*cli, "replay", str(take), "--realtime-priority", "20", "--lock-memory"])
    assert replay.returncode == 0, replay.stderr
    warnings = [line for line in replay.stderr.splitlines() if line.startswith("irmocap: warning: real-time")]
    assert len(warnings) == 1, replay.stderr  # the pipeline's and the source's threads: said once
    assert "priority 20" in warnings[0] and "setcap" in warnings[0] and "limits.conf" in warnings[0]
    assert "12" in replay.stdout  # the frames replayed all the same
    if dds_built():
        node = run_refused([*cli, "node", "--source", SYNTHETIC.format(frames=30), "--rig", str(take / "rig.toml"),
                            "--domain", str(private_domain() + 1), "--realtime-priority", "30"])
        assert node.returncode == 0, node.stderr
        warnings = [line for line in node.stderr.splitlines() if line.startswith("irmocap: warning: real-time")]
        assert len(warnings) == 1 and "priority 30" in warnings[0], node.stderr
        assert "frame sets published" in node.stdout and " 30 " in node.stdout


@pytest.mark.parametrize("value, message", [("0", "0 is not in the range 1<=x<=99"),
                                            ("100", "100 is not in the range 1<=x<=99"),
                                            ("fast", "'fast' is not a valid integer")])
@pytest.mark.parametrize("command", ["node", "replay", "serve"])
def test_a_priority_outside_1_to_99_is_refused(tmp_path, command: str, value: str, message: str) -> None:
    rig = tmp_path / "rig.toml"
    rig.write_text("")
    arguments = {"node": ["node", "--source", "synthetic", "--rig", str(rig), "--domain", "17"],
                 "replay": ["replay", str(tmp_path)], "serve": ["serve", str(tmp_path), "--natnet"]}[command]
    result = CliRunner().invoke(main, [*arguments, "--realtime-priority", value], prog_name="irmocap")
    assert result.exit_code == 2, result.output
    assert "--realtime-priority" in result.output and message in result.output


def test_the_python_api_refuses_a_priority_outside_0_to_99() -> None:
    with pytest.raises(ValueError, match="real-time priority is 1-99"):
        irmocap.Session(source=SYNTHETIC.format(frames=2), realtime_priority=100)
    if dds_built():
        with pytest.raises(ValueError, match="real-time priority is 1-99"):
            _core.run_camera_node(SYNTHETIC.format(frames=2), "unused.toml", 17, realtime_priority=-1)
