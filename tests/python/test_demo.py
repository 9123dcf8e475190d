"""README command A's demo: renders the built-in sample session and replays it."""

from __future__ import annotations

import io

from irmocap import demo


def test_demo_prints_a_per_frame_summary_of_the_sample_session(walk_2cam):
    out = io.StringIO()
    assert demo.run(cameras=2, every=50, session=walk_2cam, out=out) == 0
    text = out.getvalue()
    assert "frame" in text and "detect_ms" in text
    assert "frames replayed          184" in text
    rms = float(text.split("3D error vs truth        RMS ")[1].split(" mm")[0])
    assert 0.0 < rms < 0.5
