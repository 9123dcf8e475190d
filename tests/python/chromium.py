"""Debian's chromium for the browser tests (driven by PyPI playwright; no browser download).
Software rendering only: no GPU on the test machines (SwiftShader WebGL)."""

from pathlib import Path

CHROMIUM = Path("/usr/bin/chromium")
LAUNCH_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
               "--no-first-run", "--disable-sync", "--use-gl=swiftshader", "--enable-unsafe-swiftshader"]
