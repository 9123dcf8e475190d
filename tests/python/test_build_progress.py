"""scripts/build_progress.py, the filter between `pip install -v` and the newcomer (issue 17): the
build's [n/N] steps are shown with the time so far (every 10 % when not on a terminal), pip's
chatter is not, and the whole output goes to the log."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "build_progress.py"


def test_the_build_steps_are_shown_and_everything_is_logged(tmp_path):
    total = 200
    pip_output = ["Processing /work/main\n", "  Running command Building wheel for irmocap (pyproject.toml)\n",
                  "  -- Found OpenCV: /usr (found version \"4.6.0\")\n"]
    pip_output += [f"  [{n}/{total}] Building CXX object cpp/irmocap/detect/CMakeFiles/irmocap_detect_objects.dir/"
                   f"Unity/unity_{n}_cxx.cxx.o\n" for n in range(1, total + 1)]
    pip_output += ["Successfully installed irmocap-0.1.0\n"]
    log = tmp_path / "install.log"
    shown = subprocess.run([sys.executable, str(SCRIPT), str(log)], input="".join(pip_output), capture_output=True,
                           text=True, timeout=60, check=True).stdout.splitlines()
    assert log.read_text() == "".join(pip_output)
    # One line per tenth of the build, from the first step to the last, naming the layer.
    assert 10 <= len(shown) <= 11, shown
    assert shown[0].strip().startswith(f"[1/{total}]") and shown[-1].strip().startswith(f"[{total}/{total}]")
    assert all(line.strip().endswith("detect") and " s " in line for line in shown)
    assert not any("Found OpenCV" in line or "Successfully" in line for line in shown)
