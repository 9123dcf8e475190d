"""Issue 18: any DDS packet may be hostile. A raw writer made with the Python `cyclonedds` package
(dds_raw_writer.py, a separate DDS implementation) sends camera frames with blobs that are not finite or lie
beyond any image, one frame with 5000 blobs and an image whose size does not add up: the solver keeps the
plausible blobs, refuses the rest and counts them in Session.stats (source_rejected_blobs,
source_rejected_images)."""

from __future__ import annotations

import subprocess
import sys
import threading
from pathlib import Path

import pytest

import irmocap
from irmocap import simulate

from dds_helpers import dds_built, private_domain, use_loopback

pytestmark = pytest.mark.skipif(not dds_built(), reason="built without Cyclone DDS (IRMOCAP_WITH_DDS=OFF)")
FRAMES = 6


def test_implausible_blobs_and_images_are_refused_and_counted(tmp_path, monkeypatch) -> None:
    pytest.importorskip("cyclonedds", reason="the Python cyclonedds package (requirements-dev.txt)")
    env = use_loopback(monkeypatch)
    domain = private_domain() + 7
    rig_file = tmp_path / "rig.toml"
    simulate.thesis_rig(2, width=160, height=120, focal_px=155.0).save(rig_file)
    spec = f"dds:domain={domain}?cameras=cam0,cam1&images=1&start_ms=20000&wait_ms=5000&loss_ms=10000"
    writer_script = Path(__file__).with_name("dds_raw_writer.py")
    sets = []
    with irmocap.Session(source=spec, rig=str(rig_file), predict=False) as s:
        writer = subprocess.Popen([sys.executable, str(writer_script), str(domain), "cam0,cam1", str(FRAMES)], env=env,
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        ended = {}

        def wait_for_writer() -> None:  # a writer that fails ends the session: no hang
            ended["out"], ended["err"] = writer.communicate(timeout=60)
            if writer.returncode != 0:
                s.stop()

        watchdog = threading.Thread(target=wait_for_writer)
        watchdog.start()
        try:
            for fc in s:
                sets.append(([m[:, :2].copy() for m in fc.markers2d], [fc.image(c) is None for c in range(2)]))
            stats = s.stats
        finally:
            watchdog.join()
    out, err = ended["out"], ended["err"]
    assert writer.returncode == 0, err
    refused = int(out.split()[-1])
    assert len(sets) == FRAMES, (len(sets), stats)
    for f, (blobs, no_image) in enumerate(sets):
        assert all(no_image), f"frame {f}: an image whose size does not add up was taken"
        for c in range(2):
            pixels = blobs[c]
            assert len(pixels) == (4091 if f == 1 and c == 1 else 2), (f, c, len(pixels))
            assert (abs(pixels) < 1e5).all()
            assert pixels[:2].tolist() == [[10.0 + f, 20.0], [10.0 + f, 30.0]], (f, c, pixels[:2])
    assert stats["source_rejected_blobs"] == refused == 2 * FRAMES * 5 + 911, stats
    assert stats["source_rejected_images"] == 2, stats
