"""The Session transport the studio drives: start, pause, step, seek (modules reset), pacing."""

from __future__ import annotations

import time

import numpy as np
import pytest

import irmocap
from irmocap import simulate


def eventually(condition, what: str, timeout_s: float = 20.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return
        time.sleep(0.01)
    raise AssertionError(f"timed out waiting for {what}")


@pytest.fixture(scope="module")
def take(tmp_path_factory):
    folder = tmp_path_factory.mktemp("transport")
    rng = np.random.default_rng(5)
    markers = rng.uniform(-300, 300, (40, 12, 3)) + np.array([0.0, 0.0, 1000.0])
    irmocap.render_session(folder / "rec", simulate.thesis_rig(2), markers, 100.0)
    return folder / "rec"


class Recorder(irmocap.Module):
    def __init__(self):
        super().__init__()
        self.indices, self.resets = [], 0

    def name(self):
        return "recorder"

    def process(self, frame):
        self.indices.append(frame.index)

    def reset(self):
        self.resets += 1


def test_pause_step_seek_and_resume(take):
    s = irmocap.Session(source=f"replay:{take}")
    recorder = Recorder()
    s.add_module(recorder)
    seen = []
    s.on_frame(lambda fc: seen.append(fc.index))
    s.paused = True
    s.start()
    assert s.running and s.paused
    time.sleep(0.1)
    assert recorder.indices == []
    s.step(2)
    eventually(lambda: len(recorder.indices) == 2, "two steps")
    time.sleep(0.1)
    assert recorder.indices == [0, 1]
    s.seek(30)  # paused: nothing runs until the next step; the modules forget the past
    assert recorder.resets == 1
    s.step()
    eventually(lambda: recorder.indices[-1:] == [30], "frame 30 after the seek")
    s.paused = False
    eventually(lambda: s.finished, "the end of the replay")
    assert recorder.indices == [0, 1, *range(30, 40)]
    assert not s.running
    eventually(lambda: seen[-1:] == [39], "the callback seeing the last frame")
    s.stop()
    s.seek(0)
    s.start()  # again after the end
    eventually(lambda: s.finished, "the second replay")
    assert recorder.indices[-40:] == list(range(40))
    s.close()


def test_pacing_changes_while_running(take):
    s = irmocap.Session(source=f"replay:{take}", paced=True, speed=0.01)  # 1 frame/s
    s.on_frame(lambda fc: None)
    s.start()
    assert s.paced and s.speed == pytest.approx(0.01)
    s.set_pacing(False)
    assert not s.paced
    eventually(lambda: s.finished, "the unpaced rest of the replay")  # paced it would take 40 s
    with pytest.raises(ValueError, match="speed must be positive"):
        s.set_pacing(True, 0.0)
    s.close()
