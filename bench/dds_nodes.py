"""Camera nodes over Cyclone DDS against one process (issue 18): N simulated cameras, each replayed by
its own `irmocap node` process (a one-camera session rendered from the same take), and the solver
Session(source="dds:...") in this process; then the same take (all cameras in one session) replayed
paced in one process. Reported per run: frame sets solved, sets incomplete / late frames / dropped,
CPU per node, bytes per camera frame on the wire (payload), and the latency from a set's last
capture (the shared clock's mid-exposure instant) to the solver's result and to subscribers of the
results in their own processes (C, and the Python cyclonedds package), p50 / p99, with where it goes.

    .venv/bin/python bench/dds_nodes.py --cameras 4 --width 640 --height 480 --fps 120 --markers 100
    .venv/bin/python bench/dds_nodes.py --cameras 8 --width 1280 --height 1024 --fps 240 --markers 100 \
        --preload-mb 6000 --take-dir /tmp/take8

--preload-mb N: every replay holds its take in memory (replay:FOLDER?preload_mb=N), so that a node does
per frame what a camera host does (detect, publish), not PNG decoding. The C subscriber is
irmocap_bench_dds_subscriber (cmake --build BUILD --target irmocap_bench_dds_subscriber; BUILD is
build/dev by default, --subscriber-binary). Traffic stays on loopback (unicast discovery,
tests/python/dds_helpers.py's configuration).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import irmocap

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "python"))
from dds_helpers import LOOPBACK_CONFIG  # noqa: E402

# Reads rt/irmocap/markers (the solver's results, item 3) with the Python cyclonedds package and prints,
# per message, its stamp and when it arrived (time.monotonic_ns). Mode "poll": takes every 0.5 ms
# (time.sleep; the earlier sections' subscriber); "wait": blocks on a WaitSet with a ReadCondition
# and takes as soon as a message is in (no polling interval).
SUBSCRIBER = ("import json, sys, time; sys.path.insert(0, sys.argv[2]); import ros2_subscriber as r; "
              "from cyclonedds.domain import DomainParticipant; from cyclonedds.sub import DataReader; "
              "from cyclonedds.topic import Topic; from cyclonedds.core import Qos, Policy, WaitSet, ReadCondition, "
              "SampleState, ViewState, InstanceState; "
              "from cyclonedds.util import duration; p = DomainParticipant(int(sys.argv[1])); mode = sys.argv[3]; "
              "q = Qos(Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100)), "
              "Policy.History.KeepLast(1000)); "
              "rd = DataReader(p, Topic(p, 'rt/irmocap/markers', r.PoseArray_), qos=q); "
              "ws = WaitSet(p); rc = ReadCondition(rd, SampleState.Any | ViewState.Any | InstanceState.Any); "
              "ws.attach(rc); print('ready', flush=True); "
              "out = []; last = time.monotonic()\n"
              "while time.monotonic() - last < (3.0 if out else float(sys.argv[4])):\n"
              "    if mode == 'wait': ws.wait(duration(milliseconds=100))\n"
              "    for m in rd.take(N=100):\n"
              "        out.append((m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, time.monotonic_ns())); "
              "last = time.monotonic()\n"
              "    if mode == 'poll': time.sleep(0.0005)\n"
              "print(json.dumps(out), flush=True)")

NODE = ("import json, sys, irmocap; a = json.loads(sys.argv[1]); "
        "print(json.dumps(irmocap._core.run_camera_node(a['source'], a['rig'], a['domain'], a['cameras'], "
        "wait_for_solver_s=60.0, clock_start_ns=a['clock_start_ns'], realtime_priority=a['realtime_priority'], "
        "lock_memory=a['lock_memory'])))")


def moving_markers(count: int, frames: int, fps: float, seed: int = 7) -> np.ndarray:
    """`count` markers in a 1.2 m box around the ring's target, each circling slowly (50 mm, 0.5 Hz)."""
    rng = np.random.default_rng(seed)
    base = rng.uniform(-600.0, 600.0, size=(count, 3)) + np.array([0.0, 0.0, 1000.0])
    phase = rng.uniform(0.0, 2 * np.pi, size=count)
    t = np.arange(frames)[:, None] / fps
    out = np.repeat(base[None], frames, axis=0)
    out[:, :, 0] += 50.0 * np.cos(2 * np.pi * 0.5 * t + phase)
    out[:, :, 1] += 50.0 * np.sin(2 * np.pi * 0.5 * t + phase)
    return out


def percentiles(values: list[float]) -> str:
    if not values:
        return "-"
    return f"{np.percentile(values, 50):.2f} / {np.percentile(values, 99):.2f}"


def run_in_process(take: Path, preload_mb: int) -> dict:
    latencies, pipeline, frames = [], [], 0
    modules: dict[str, list[float]] = {}
    load0 = os.getloadavg()[0]
    cpu0 = time.process_time()
    t0 = time.monotonic()
    spec = f"replay:{take}" + (f"?preload_mb={preload_mb}" if preload_mb else "")
    with irmocap.Session(source=spec, paced=True, predict=False) as s:
        open_s = time.monotonic() - t0  # with preload_mb: decoding the whole take
        cpu_open = time.process_time() - cpu0
        wall0 = time.monotonic()
        for fc in s:
            frames += 1
            if fc.capture_to_result_ms is not None:
                latencies.append(fc.capture_to_result_ms)
                pipeline.append(fc.latency_ms)
                for module, ms in fc.timings_ms.items():
                    modules.setdefault(module, []).append(ms)
        stats = s.stats
    return {"frames": frames, "latency": latencies, "pipeline": pipeline, "dropped": stats["source_dropped"],
            "cpu_s": time.process_time() - cpu0 - cpu_open, "wall_s": time.monotonic() - wall0, "open_s": open_s,
            "modules": modules,
            "load": (load0, os.getloadavg()[0])}


# Cyclone DDS's own threads that carry a sample: the receive thread (all sockets on one: Cyclone 0.10
# cannot configure its separate unicast and multicast receive threads), the delivery queue and the
# timed-event thread (heartbeats, retransmits).
CYCLONE_THREADS = ("recv", "dq.user", "tev")


def cyclone_config(fragment_bytes: int, thread_priority: int = 0) -> str:
    """The loopback configuration; fragment_bytes > 0: Cyclone's FragmentSize (default 1344 B, so that a
    100-marker camera frame of 5.7 kB goes as 5 datagrams) raised to it, and MaxMessageSize with it.
    thread_priority > 0: Cyclone's receive and event threads under SCHED_FIFO at it (its Threads setting)."""
    config = LOOPBACK_CONFIG
    if fragment_bytes > 0:
        sizes = (f"<FragmentSize>{fragment_bytes} B</FragmentSize>"
                 f"<MaxMessageSize>{max(fragment_bytes, 14720)} B</MaxMessageSize>")
        config = config.replace("</General>", sizes + "</General>", 1)
    if thread_priority > 0:
        threads = "".join(f"<Thread name='{name}'><Scheduling><Class>realtime</Class><Priority>{thread_priority}"
                          f"</Priority></Scheduling></Thread>" for name in CYCLONE_THREADS)
        config = config.replace("</Domain>", f"<Threads>{threads}</Threads><Internal><MultipleReceiveThreads>false"
                                f"</MultipleReceiveThreads></Internal></Domain>", 1)
    return config


def run_nodes(root: Path, names: list[str], rig_file: Path, fps: float, domain: int, preload_mb: int,
              lead_s: float, subscriber_kinds: list[str], subscriber_binary: Path, fragment_bytes: int = 0,
              realtime_priority: int = 0, lock_memory: bool = False, realtime_dds: bool = False) -> dict:
    config = cyclone_config(fragment_bytes, realtime_priority if realtime_dds else 0)
    env = dict(os.environ, CYCLONEDDS_URI=config)
    os.environ["CYCLONEDDS_URI"] = config
    # Start() waits for every camera's first frame: the nodes' clock starts lead_s on.
    spec = f"dds:domain={domain}?cameras={','.join(names)}&fps={fps:g}&start_ms={int(lead_s * 1000) + 60000}"
    latencies, handed, pipeline, queued, frames = [], [], [], [], 0
    modules: dict[str, list[float]] = {}  # the solver's pipeline, per module
    load0 = os.getloadavg()[0]
    subscribers = {}
    first_wait_s = lead_s + 60.0  # how long a subscriber waits for the first message
    for kind in subscriber_kinds:
        if kind == "c":
            command = [str(subscriber_binary), str(domain), f"{first_wait_s:.0f}"]
        else:  # python-poll (the earlier sections' reader) or python-wait
            command = [sys.executable, "-c", SUBSCRIBER, str(domain),
                       str(Path(__file__).resolve().parents[1] / "tests" / "python"), kind.split("-")[1],
                       f"{first_wait_s:.0f}"]
        if realtime_priority and kind == "c":  # the client as a real-time client runs (chrt: SCHED_FIFO)
            command = ["chrt", "-f", str(realtime_priority), *command]
        subscribers[kind] = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, text=True)
    for subscriber in subscribers.values():
        assert subscriber.stdout.readline().strip() == "ready"
    cpu0 = time.process_time()
    with irmocap.Session(source=spec, rig=str(rig_file), predict=False, realtime_priority=realtime_priority,
                         lock_memory=lock_memory) as s:
        s.add_module(irmocap.dds_results(domain, wait_for_subscriber_s=30.0))
        # Every node is up (and has its take in memory) by then.
        clock_start_ns = time.monotonic_ns() + int(lead_s * 1e9)
        nodes = []
        for name in names:
            source = f"replay:{root / name}" + (f"?preload_mb={preload_mb}" if preload_mb else "")
            args = {"source": source, "rig": str(rig_file), "domain": domain, "cameras": [name],
                    "clock_start_ns": clock_start_ns, "realtime_priority": realtime_priority,
                    "lock_memory": lock_memory}
            nodes.append(subprocess.Popen([sys.executable, "-c", NODE, json.dumps(args)], env=env,
                                          stdout=subprocess.PIPE, text=True))
        for fc in s:
            if frames == 0:
                cpu0 = time.process_time()  # the solver's CPU from its first set on
                wall0 = time.monotonic()
                load0 = os.getloadavg()[0]
            frames += 1
            if fc.capture_to_result_ms is not None:
                latencies.append(fc.capture_to_result_ms)
                # Where the time goes: due -> handed to the pipeline (the node, DDS, the synchronizer, the
                # source's queue), then the pipeline.
                handed.append(fc.capture_to_result_ms - fc.latency_ms)
                pipeline.append(fc.latency_ms)
                queued.append(fc.latency_ms - fc.pipeline_ms)  # the source's queue, the pipeline thread's wake-up
                for module, ms in fc.timings_ms.items():
                    modules.setdefault(module, []).append(ms)
        cpu_s = time.process_time() - cpu0
        wall_s = time.monotonic() - wall0 if frames else 0.0
        stats = s.stats
    load1 = os.getloadavg()[0]
    to_subscriber = {}
    for mode, subscriber in subscribers.items():
        arrivals = json.loads(subscriber.communicate(timeout=60)[0].strip().splitlines()[-1])
        assert subscriber.returncode == 0, mode
        # A set's markers message is stamped with its mid-exposure time in the take (frame k: k periods);
        # it was due at clock_start + that.
        to_subscriber[mode] = [(arrived - (clock_start_ns + stamp)) * 1e-6 for stamp, arrived in arrivals]
    node_stats, node_cpu = [], []
    for node in nodes:
        _, status, usage = os.wait4(node.pid, 0)
        node_cpu.append(usage.ru_utime + usage.ru_stime)
        node_stats.append(json.loads(node.stdout.read().strip().splitlines()[-1]))
    return {"frames": frames, "latency": latencies, "handed": handed, "pipeline": pipeline, "queued": queued,
            "to_subscriber": to_subscriber, "clock_start_ns": clock_start_ns, "dropped": stats["source_dropped"],
            "incomplete": stats["source_incomplete_sets"], "late": stats["source_late_frames"],
            "cpu_s": cpu_s, "wall_s": wall_s, "modules": modules, "node_cpu_s": node_cpu, "node_stats": node_stats, "load": (load0, load1)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cameras", type=int, default=4)
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--fps", type=float, default=120.0)
    parser.add_argument("--markers", type=int, default=100)
    parser.add_argument("--seconds", type=float, default=2.0)
    parser.add_argument("--preload-mb", type=int, default=0,
                        help="Each replay (every node's, and the one process's) holds its whole take in memory, at "
                             "most this many MB (replay:FOLDER?preload_mb=N): per frame a node only detects and "
                             "publishes, as a camera host does. 0: decode the PNGs as the frames go out.")
    parser.add_argument("--subscribers", default="python-poll,c",
                        help="Readers of the results, each in its own process: python-poll (the Python cyclonedds "
                             "package, taking every 0.5 ms: the earlier sections'), python-wait (the same on a "
                             "WaitSet), c (irmocap_bench_dds_subscriber: C on a WaitSet, no Python deserialization).")
    parser.add_argument("--subscriber-binary", type=Path,
                        default=Path(__file__).resolve().parents[1] / "build" / "dev" / "bench" /
                        "irmocap_bench_dds_subscriber",
                        help="The C subscriber (cmake --build BUILD --target irmocap_bench_dds_subscriber).")
    parser.add_argument("--fragment-bytes", type=int, default=0,
                        help="Cyclone DDS's FragmentSize for the node run (0: its default, 1344 B): on loopback "
                             "(MTU 64 kB) a larger one sends each camera frame as one datagram.")
    parser.add_argument("--realtime-priority", type=int, default=0,
                        help="1-99: every node's loop and source thread, the solver's source and pipeline threads and "
                             "the C subscriber under SCHED_FIFO at this priority (0: the normal scheduler).")
    parser.add_argument("--lock-memory", action="store_true", help="Nodes and solver mlockall their memory.")
    parser.add_argument("--realtime-dds", action="store_true",
                        help="With --realtime-priority: Cyclone DDS's receive and event threads too (its Threads "
                             "configuration), in every process.")
    parser.add_argument("--no-one-process", action="store_true",
                        help="Only the node run (the nodes' clock starts --lead-s on).")
    parser.add_argument("--lead-s", type=float, default=60.0,
                        help="With --no-one-process: the nodes' clock starts this long after they are launched "
                             "(Python's start-up and each node's preload).")
    parser.add_argument("--take-dir", default="",
                        help="Render the take into this folder, or reuse it if it holds this very take (rendering "
                             "8 x 1280x1024 takes minutes); default: a temporary folder.")
    args = parser.parse_args()
    kinds = [k.strip() for k in args.subscribers.split(",") if k.strip()]
    if not 0 <= args.realtime_priority <= 99:
        parser.error("--realtime-priority: 1-99 (0: off)")
    if args.realtime_dds and not args.realtime_priority:
        parser.error("--realtime-dds needs --realtime-priority")
    if not set(kinds) <= {"python-poll", "python-wait", "c"} or not kinds:
        parser.error("--subscribers: python-poll, python-wait and/or c")
    if "c" in kinds and not args.subscriber_binary.is_file():
        parser.error(f"--subscriber-binary: {args.subscriber_binary} not built")
    frames = int(round(args.seconds * args.fps))
    rig = irmocap.ring_rig(args.cameras, focal_px=620.0 * args.width / 640, width=args.width, height=args.height)
    names = rig.names
    positions = moving_markers(args.markers, frames, args.fps)
    with tempfile.TemporaryDirectory(prefix="irmocap_dds_bench_") as tmp:
        root = Path(args.take_dir) if args.take_dir else Path(tmp)
        t0 = time.monotonic()
        made = {"cameras": args.cameras, "width": args.width, "height": args.height, "fps": args.fps,
                "markers": args.markers, "frames": frames}
        done = root / "rendered.json"
        if not (done.is_file() and json.loads(done.read_text()) == made):
            if root.exists() and args.take_dir:
                shutil.rmtree(root)
            irmocap.render_session(root / "all", rig, positions, args.fps)
            for k, name in enumerate(names):  # one session per node: each decodes only its camera
                irmocap.render_session(root / name, irmocap.Rig([rig[k]]), positions, args.fps)
            done.write_text(json.dumps(made))
        render_s = time.monotonic() - t0
        rig_file = root / "all" / "rig.toml"
        if args.no_one_process:
            local = {"frames": 0, "latency": [], "pipeline": [], "dropped": 0, "cpu_s": 0.0, "wall_s": 0.0,
                     "open_s": 0.0, "modules": {}, "load": (0.0, 0.0)}
            lead_s = args.lead_s
        else:
            local = run_in_process(root / "all", args.preload_mb)
            # The nodes start on a clock this far ahead: Python's start-up, and decoding the take (the one process
            # decoded all of it in open_s, on both cores too).
            # (The nodes decode one thread each, on the cores the one process's two threads had; a node still
            # decoding when the clock starts would take the others' CPU: the run reports the margin.)
            lead_s = 15.0 + (2.5 * local["open_s"] if args.preload_mb else 0.0)
        distributed = run_nodes(root, names, rig_file, args.fps, 100 + os.getpid() % 120, args.preload_mb, lead_s,
                                kinds, args.subscriber_binary, args.fragment_bytes, args.realtime_priority,
                                args.lock_memory, args.realtime_dds)
    samples = sum(n["samples"] for n in distributed["node_stats"])
    wire_bytes = sum(n["bytes"] for n in distributed["node_stats"])
    node_cpu = distributed["node_cpu_s"]
    node_sets = [n["sets"] for n in distributed["node_stats"]]
    work = [n["detect_s"] + n["publish_s"] for n in distributed["node_stats"]]
    detect_ms = [1e3 * n["detect_s"] / max(n["sets"], 1) for n in distributed["node_stats"]]
    publish_ms = [1e3 * n["publish_s"] / max(n["samples"], 1) for n in distributed["node_stats"]]
    print(f"\n{args.cameras} cameras {args.width}x{args.height} at {args.fps:g} frames/s, {args.markers} markers, "
          f"{frames} frame sets ({args.seconds:g} s); rendering took {render_s:.0f} s; "
          f"{'preloaded (preload_mb=%d)' % args.preload_mb if args.preload_mb else 'PNGs decoded as the frames go'}; "
          f"the one process opened its replay in {local['open_s']:.1f} s, the nodes' clock started {lead_s:.0f} s on; "
          + (f"real-time: SCHED_FIFO {args.realtime_priority} (nodes, solver, C subscriber"
             f"{', Cyclone threads' if args.realtime_dds else ''}{', mlockall' if args.lock_memory else ''})"
             if args.realtime_priority else "real-time: off") + "\n")
    subs = distributed["to_subscriber"]
    labels = {"python-poll": "Python, polling 0.5 ms", "python-wait": "Python, WaitSet", "c": "C, WaitSet"}
    print("| run | load (start, end) | sets solved | incomplete / late / dropped | CPU | bytes per camera frame | "
          "capture -> 3D ms p50 / p99 | " + " | ".join(f"-> a DDS subscriber ({labels[k]}) ms p50 / p99" for k in kinds)
          + " |")
    print("|---|---|---|---|---|---|---|" + "---|" * len(kinds))
    print(f"| {args.cameras} node processes + solver | {distributed['load'][0]:.1f}, {distributed['load'][1]:.1f} | "
          f"{distributed['frames']} of {frames} | "
          f"{distributed['incomplete']} / {distributed['late']} / {distributed['dropped']} | "
          f"per node: detect + publish {np.mean(work) / args.seconds * 100:.0f} % of a core, the process "
          f"{np.mean(node_cpu):.1f} s (with Python's start-up{' and the preload' if args.preload_mb else ''}); "
          f"solver {distributed['cpu_s']:.1f} s of CPU in {distributed['wall_s']:.1f} s (this process, with its "
          f"Python loop) | "
          f"{wire_bytes / max(samples, 1):.0f} | {percentiles(distributed['latency'])} | "
          + " | ".join(f"{percentiles(subs[k])} ({len(subs[k])} messages)" for k in kinds) + " |")
    print(f"| one process (paced replay) | {local['load'][0]:.1f}, {local['load'][1]:.1f} | {local['frames']} of {frames} | "
          f"- / - / {local['dropped']} | {local['cpu_s']:.1f} s of CPU in {local['wall_s']:.1f} s "
          f"({'detection' if args.preload_mb else 'decoding, detection'}, reconstruction) | - | "
          f"{percentiles(local['latency'])} |" + " - |" * len(kinds))
    print("\none process, per module ms p50 / p99: " + ", ".join(f"{m} {percentiles(v)}" for m, v in local["modules"].items()))
    print(f"\nnodes: sets published {min(node_sets)}-{max(node_sets)}; detection {min(detect_ms):.3f}-{max(detect_ms):.3f} "
          f"ms a frame, dds_write {min(publish_ms):.3f}-{max(publish_ms):.3f} ms; due -> handed to the solver's pipeline "
          f"{percentiles(distributed['handed'])} ms, then the pipeline {percentiles(distributed['pipeline'])} ms, of which "
          f"waiting in the source's queue for the pipeline thread {percentiles(distributed['queued'])} ms "
          f"(p50 / p99); per module "
          + ", ".join(f"{m} {percentiles(v)}" for m, v in distributed["modules"].items()))
    margin_s = [(distributed["clock_start_ns"] - n["ready_ns"]) * 1e-9 for n in distributed["node_stats"]]
    print(f"\nnodes ready (source open{', take in memory' if args.preload_mb else ''}) {min(margin_s):.1f}-"
          f"{max(margin_s):.1f} s before the clock started" + ("" if min(node_sets) == frames else
          f"; NOT EVERY NODE PUBLISHED EVERY SET (a node started late begins at the current frame)"))
    print("nodes behind their clock (publish - due) p50 / p99 per node: " +
          ", ".join(f"{n['behind_ms_p50']:.2f} / {n['behind_ms_p99']:.2f}" for n in distributed["node_stats"]) + " ms")
    behind = [n["behind_ms_mean"] for n in distributed["node_stats"]]
    print(f"\nnodes behind their clock (publish - due), mean per node: {', '.join(f'{b:.2f}' for b in behind)} ms; "
          f"worst {max(n['behind_ms_max'] for n in distributed['node_stats']):.1f} ms\n")


if __name__ == "__main__":
    main()
