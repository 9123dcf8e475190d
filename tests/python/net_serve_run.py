"""Run inside a private network namespace (see test_serve_status.py): `irmocap serve` on a session
folder (rec/, models.toml, actor.mocap) with clients we did not write connecting and leaving, and
what serve wrote on stderr, taken with the time each piece arrived. argv:

  plain FOLDER CONFIG  stderr is a pipe: --vrpn, --natnet-unicast, --vmc and --lsl (CONFIG: an LSL
                       api config keeping discovery on loopback) for 10 s; from 1.5 s to about
                       6.5 s a VRPN client (motioncapture), a NatNet unicast client (natnet) and a
                       pylsl inlet.
  tty FOLDER           stderr is a terminal (a pty): --vrpn for 4 s; from 0.5 s to about 2.5 s a
                       VRPN client.

Prints one line 'RESULT <json>': the pieces [seconds since serve said it streams, text] and its
exit code."""

import json
import os
import pty
import select
import subprocess
import sys
import threading
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
MODE, FOLDER = sys.argv[1], Path(sys.argv[2])
SERVE = [sys.executable, "-c", "from irmocap.cli import main; main()", "serve", str(FOLDER / "rec"),
         "--models", str(FOLDER / "models.toml"), "--mocap", str(FOLDER / "actor.mocap"), "--loop"]


def vrpn_client(seconds):
    """net_vrpn_run.py's motioncapture VRPN client, a process of its own (its connect can block)."""
    return subprocess.Popen([sys.executable, str(HERE / "net_vrpn_run.py"), "client", str(seconds)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def read_all(fd, started, pieces, process):
    """Everything written to `fd` until `process` ends, as [seconds since `started`, text]."""
    while True:
        ready, _, _ = select.select([fd], [], [], 0.1)
        if ready:
            try:
                data = os.read(fd, 65536)
            except OSError:  # a pty's reader gets EIO once the writer is gone
                break
            if not data:
                break
            pieces.append([time.perf_counter() - started, data.decode(errors="replace")])
        elif process.poll() is not None:
            break


def start_serve(options, stderr, env):
    """serve with `options`, its stderr to `stderr`; returns once it says it is streaming (stdout),
    with the time it did: the clients' timeline starts there, whatever serve's start-up took."""
    serve = subprocess.Popen(SERVE + options, stdout=subprocess.PIPE, stderr=stderr, env=env)
    for line in serve.stdout:
        if line.startswith(b"streaming "):
            break
    else:
        raise SystemExit(f"serve ended before streaming (exit code {serve.wait()})")
    threading.Thread(target=serve.stdout.read, daemon=True).start()  # the summary table, when it ends
    return serve, time.perf_counter()


def run_plain(config):
    import natnet
    import pylsl

    options = ["--vrpn", "3883", "--natnet-unicast", "--vmc", "127.0.0.1:39539", "--lsl", "--seconds", "10"]
    serve, started = start_serve(options, subprocess.PIPE, dict(os.environ, LSLAPICFG=config))
    pieces = []
    reader = threading.Thread(target=read_all, args=(serve.stderr.fileno(), started, pieces, serve))
    reader.start()
    time.sleep(1.5)
    vrpn = vrpn_client(5.0)
    nat = natnet.NatNetClient(server_ip_address="127.0.0.1", local_ip_address="127.0.0.1", use_multicast=False)
    nat.connect(timeout=5.0)
    nat.run_async()  # keep-alives: the server keeps it as a client
    found = pylsl.resolve_byprop("name", "irmocap skeleton", timeout=5.0)
    inlet = pylsl.StreamInlet(found[0])
    inlet.open_stream(timeout=5.0)
    vrpn.wait(timeout=20)
    nat.shutdown()
    inlet.close_stream()
    serve.wait(timeout=30)
    reader.join()
    return {"pieces": pieces, "returncode": serve.returncode}


def run_tty():
    master, slave = pty.openpty()
    serve, started = start_serve(["--vrpn", "3883", "--seconds", "4"], slave, dict(os.environ, COLUMNS="200"))
    os.close(slave)
    pieces = []
    reader = threading.Thread(target=read_all, args=(master, started, pieces, serve))
    reader.start()
    time.sleep(0.5)
    vrpn_client(2.0).wait(timeout=20)
    serve.wait(timeout=30)
    reader.join()
    return {"pieces": pieces, "returncode": serve.returncode}


result = run_plain(sys.argv[3]) if MODE == "plain" else run_tty()
print("RESULT " + json.dumps(result), flush=True)
os._exit(0)  # client threads may be blocked in recvfrom
