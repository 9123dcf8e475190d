"""`irmocap serve` shows what it is doing while it streams: per output the clients connected (where
the protocol knows them), frames/s sent and frames dropped. In a log (stderr not a terminal) a
plain line every few seconds and one at the end; on a terminal a line redrawn about twice a second.
Real clients connect and leave meanwhile, inside a private network namespace."""

from __future__ import annotations

import re

from irmocap.lsl import loopback_config
from net_helpers import run_in_network_namespace
from test_mocap_session import FPS, actor_session  # noqa: F401  (the rendered actor fixture)

ANSI = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]")


def outputs(line):
    """{output: (clients words, frames/s, dropped)} of one status line."""
    return {m[1]: (m[2], float(m[3]), int(m[4]))
            for m in re.finditer(r"(vrpn|natnet|vmc|lsl) ([a-z0-9 -]+?), (\d+) frames/s, (\d+) dropped", line)}


def test_a_log_gets_a_plain_line_every_few_seconds(actor_session, tmp_path):  # noqa: F811
    folder, _, _ = actor_session
    config = loopback_config(tmp_path / "lsl_api.cfg")
    result = run_in_network_namespace("net_serve_run.py", "plain", folder, config, timeout=120,
                                      result_prefix="RESULT ")
    assert result["returncode"] == 0, result["pieces"]
    lines = [(t, line) for t, text in result["pieces"] for line in text.splitlines() if line.startswith("streaming ")]
    # 10 s of streaming: a line every 3 s and the last one when it ends.
    assert 3 <= len(lines) <= 5, lines
    assert all(2.0 < b[0] - a[0] < 4.5 for a, b in zip(lines[:-2], lines[1:-1])), lines
    assert not any("\x1b" in line for _, line in lines), "escape codes in a log"
    seen = [outputs(line) for _, line in lines]
    assert all(set(s) == {"vrpn", "natnet", "vmc", "lsl"} for s in seen), lines
    # While the clients are there (1.5 s to about 6.5 s): each known one, at the session's rate.
    during = [s for (t, _), s in zip(lines, seen) if 2.5 < t < 6.5]
    assert during, lines
    for s in during:
        assert s["vrpn"][0] == "1 client" and s["natnet"][0] == "1 client", lines
        assert s["vmc"][0] == "send-only" and s["lsl"][0] == "inlet connected", lines
        for clients, rate, dropped in s.values():
            assert 0.5 * FPS < rate < 1.25 * FPS and dropped == 0, lines  # (a loaded machine lags)
    # The VRPN client left: the last line says so.
    assert seen[-1]["vrpn"][0] == "0 clients", lines


def test_a_terminal_gets_a_line_redrawn_twice_a_second(actor_session):  # noqa: F811
    folder, _, _ = actor_session
    result = run_in_network_namespace("net_serve_run.py", "tty", folder, timeout=120, result_prefix="RESULT ")
    assert result["returncode"] == 0, result["pieces"]
    text = "".join(piece for _, piece in result["pieces"])
    assert "\x1b[" in text, "no live display on a terminal"
    # Each redraw goes back to the start of the line; 4 s at about 2 per second.
    draws = [ANSI.sub("", d) for d in ANSI.sub(lambda m: m[0] if m[0] == "\x1b[2K" else "", text).split("\x1b[2K")]
    draws = [outputs(d) for d in draws if "frames/s" in d]
    assert 6 <= len(draws) <= 10, text
    clients = [d["vrpn"][0] for d in draws]
    assert "1 client" in clients and clients[-1] == "0 clients", clients
    assert any(0.5 * FPS < d["vrpn"][1] < 1.25 * FPS for d in draws), draws
