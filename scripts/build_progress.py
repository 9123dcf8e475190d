"""Shows a long build's progress without its noise: reads `pip install -v` output on stdin, writes
every line to a log file, and prints ninja's `[n/N]` steps with the time so far — on one refreshed
line in a terminal, every 10 % otherwise. (scripts/build_package.sh prints the log's end when the
build fails.)

    pip install -v . 2>&1 | python scripts/build_progress.py build/install.log
"""

from __future__ import annotations

import re
import sys
import time
from pathlib import Path

NINJA_STEP = re.compile(r"^\[(\d+)/(\d+)\]\s+(.*)$")


def short_target(text: str) -> str:
    """'Building CXX object cpp/irmocap/detect/CMakeFiles/...dir/Unity/unity_0_cxx.cxx.o' -> 'detect'."""
    match = re.search(r"(cpp/irmocap/\w+|bindings|tests/\w+|bench)/", text)
    return match.group(1).removeprefix("cpp/irmocap/") if match else text.split(" ")[-1][-40:]


def main() -> int:
    log_path = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("build/install.log")
    log_path.parent.mkdir(parents=True, exist_ok=True)
    interactive = sys.stdout.isatty()
    started = time.monotonic()
    last_tenth = -1
    with log_path.open("w") as log:
        for line in sys.stdin:
            log.write(line)
            step = NINJA_STEP.match(line.strip())
            if step is None:
                continue
            done, total = int(step.group(1)), int(step.group(2))
            elapsed = time.monotonic() - started
            text = f"  [{done}/{total}] {elapsed:4.0f} s  {short_target(step.group(3))}"
            if interactive:
                sys.stdout.write("\r" + text.ljust(72)[:100])
                sys.stdout.flush()
            elif done * 10 // total != last_tenth:
                last_tenth = done * 10 // total
                print(text, flush=True)
    if interactive:
        sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
