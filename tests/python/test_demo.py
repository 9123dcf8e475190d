"""README command A's demo: renders the built-in sample session and replays it."""

from __future__ import annotations

import io
import tempfile
from pathlib import Path

from irmocap import demo


def test_demo_prints_a_per_frame_summary_of_the_sample_session(walk_2cam):
    out = io.StringIO()
    assert demo.run(cameras=2, every=50, session=walk_2cam, out=out) == 0
    text = out.getvalue()
    assert "frame" in text and "detect_ms" in text
    assert "frames replayed          184" in text
    rms = float(text.split("3D error vs truth        RMS ")[1].split(" mm")[0])
    assert 0.0 < rms < 0.5


def test_the_plain_demo_ends_with_the_next_commands(walk_2cam, tmp_path):
    """A newcomer's next step is on the screen: activating the environment (where `irmocap` is),
    the command line on a kept session, the studio; a temporary session's demo says how to keep one."""
    out = io.StringIO()
    assert demo.run(cameras=2, every=500, session=walk_2cam, out=out) == 0
    text = out.getvalue().split("\nnext")[1]
    assert f"irmocap replay {walk_2cam}" in text and f"irmocap ui {walk_2cam}" in text
    if demo.activation_hint():  # the tests run in .venv
        assert demo.activation_hint() in text and text.index("activate") < text.index("irmocap replay")
    assert "demo --actor" in text and "demo --wand" in text
    assert "keep the sample session" not in text
    temporary = io.StringIO()
    demo.print_next_steps(Path(tempfile.gettempdir()) / "irmocap-demo-x" / "walk_2cam", temporary)
    assert "irmocap demo --session /tmp/walk    # keep the sample session" in temporary.getvalue()
