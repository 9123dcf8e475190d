"""The README's streaming section runs as written: its `irmocap demo --actor` and `irmocap serve`
commands, then each of its client examples (the ```python blocks that start with
'# client example: PROTOCOL'), inside a private network namespace shaped like a usual machine
(net_helpers' "host"). What they print is in the units and axes the README states: the sample
actor's head model is 1.76-1.78 m above the floor and its vest about 1.0 m, so the up axis and
the unit of each protocol show in its numbers."""

from __future__ import annotations

import json
import re
from pathlib import Path


from irmocap.lsl import loopback_config
from net_helpers import run_in_network_namespace

README = Path(__file__).resolve().parents[2] / "README.md"
MARKER = "# client example: "
# Per protocol: the index of the up axis in what the example prints, and metres per printed unit.
EXPECTED = {"VRPN": (2, 1.0), "NatNet": (1, 1.0), "VMC": (1, 1.0), "LSL": (2, 0.001)}
HEIGHT_M = {"head": (1.70, 1.85), "vest": (0.90, 1.10)}
NUMBER = r"(-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?)"
LINE = re.compile(rf"^(\w+) [\[(]\s*{NUMBER}[,\s]+{NUMBER}[,\s]+{NUMBER}\s*[\])]")


def streaming_section() -> str:
    text = README.read_text()
    start = text.index("## Streaming to other software")
    return text[start:text.index("\n## ", start + 1)]


def client_examples() -> dict[str, str]:
    blocks = re.findall(r"```python\n(.*?)```", streaming_section(), re.DOTALL)
    return {b.splitlines()[0][len(MARKER):].strip(): b for b in blocks if b.startswith(MARKER)}


def test_the_readme_has_a_client_per_protocol_and_says_units_and_axes():
    assert set(client_examples()) == set(EXPECTED)
    table = streaming_section()
    for protocol, unit, axes in (("VRPN", "metres", "Z up"), ("NatNet 4.1", "metres", "Y up"),
                                 ("VMC", "metres", "Y up"), ("LSL", "millimetres", "Z up")):
        row, = [line for line in table.splitlines() if line.startswith(f"| {protocol} ")]
        assert f"| {unit} |" in row and axes in row, row


def test_the_readme_client_examples_receive_the_served_session(tmp_path):
    examples = tmp_path / "examples"
    examples.mkdir()
    for protocol, code in client_examples().items():
        (examples / f"{protocol}.py").write_text(code)
    commands = [line.strip() for block in re.findall(r"```sh\n(.*?)```", streaming_section(), re.DOTALL)
                for line in block.splitlines() if line.startswith("irmocap ")]
    (examples / "commands.json").write_text(json.dumps(commands))
    config = loopback_config(tmp_path / "lsl_api.cfg")
    results = run_in_network_namespace("net_readme_run.py", tmp_path / "actor", examples, config, timeout=400,
                                       network="host", result_prefix="RESULT ")
    assert set(results) == set(EXPECTED)
    for protocol, (up, metres_per_unit) in EXPECTED.items():
        run = results[protocol]
        assert run["returncode"] == 0, (protocol, run["stderr"], run["stdout"][-1000:])
        poses = [LINE.match(line) for line in run["stdout"].splitlines()]
        poses = [(m[1], [float(v) * metres_per_unit for v in m.groups()[1:]]) for m in poses if m]
        for name, (low, high) in HEIGHT_M.items():
            seen = [p for n, p in poses if n == name]
            assert len(seen) >= 10, (protocol, name, run["stdout"][-1000:])
            for p in seen:
                assert low < p[up] < high, (protocol, name, p)  # the up axis, in the unit stated
                assert all(abs(v) < 1.0 for i, v in enumerate(p) if i != up), (protocol, name, p)
