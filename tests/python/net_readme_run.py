"""Run inside a private network namespace (see test_readme_clients.py): the README's streaming
commands (its `irmocap demo --actor` and `irmocap serve` lines, with /tmp/actor replaced by
argv[1]), then each client example in argv[2] (files <protocol>.py) against the running serve, one
after the other, each with a timeout (motioncapture's connect blocks while no server answers).
argv[3]: an LSL api config keeping discovery on loopback (set for serve and the clients).
Prints one line 'RESULT <json>': per example its exit code, stdout and stderr's end."""

import json
import os
import shlex
import subprocess
import sys
import threading
from pathlib import Path

folder, examples, config = sys.argv[1], Path(sys.argv[2]), sys.argv[3]
env = dict(os.environ, LSLAPICFG=config)
irmocap = str(Path(sys.executable).parent / "irmocap")  # the installed command, as the README runs it


def command(line):
    words = shlex.split(line.replace("/tmp/actor", folder))
    assert words[0] == "irmocap", line
    return [irmocap] + words[1:]


commands = json.loads((examples / "commands.json").read_text())
demo = [c for c in commands if c.startswith("irmocap demo")]
serve_line, = [c for c in commands if c.startswith("irmocap serve")]
for line in demo:
    subprocess.run(command(line), check=True, env=env, stdout=subprocess.DEVNULL, timeout=300)
serve = subprocess.Popen(command(serve_line), stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
for out in serve.stdout:
    if out.startswith(b"streaming "):
        break
else:
    raise SystemExit(f"serve ended before streaming: {serve.stderr.read().decode()[-2000:]}")
threading.Thread(target=serve.stdout.read, daemon=True).start()
threading.Thread(target=serve.stderr.read, daemon=True).start()  # the live line
results = {}
for example in sorted(examples.glob("*.py")):
    try:
        run = subprocess.run([sys.executable, str(example)], capture_output=True, text=True, env=env, timeout=60)
        results[example.stem] = {"returncode": run.returncode, "stdout": run.stdout, "stderr": run.stderr[-2000:]}
    except subprocess.TimeoutExpired as timeout:
        results[example.stem] = {"returncode": None, "stdout": (timeout.stdout or b"").decode(),
                                 "stderr": "timed out after 60 s"}
serve.terminate()
serve.wait(timeout=30)
print("RESULT " + json.dumps(results), flush=True)
