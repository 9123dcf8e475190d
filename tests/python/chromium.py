"""Debian's chromium for the browser tests (driven by PyPI playwright; no browser download).
Software rendering only: no GPU on the test machines (SwiftShader WebGL)."""

from pathlib import Path

CHROMIUM = Path("/usr/bin/chromium")
LAUNCH_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
               "--no-first-run", "--disable-sync", "--use-gl=swiftshader", "--enable-unsafe-swiftshader"]


def open_studio_page(playwright, url: str):
    """Headless Chromium on the studio at `url`, once the page has its hello, with the calibration
    wizard opened: (browser, page, errors), errors collecting the page's uncaught exceptions."""
    browser = playwright.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=LAUNCH_ARGS)
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.goto(url)
    page.wait_for_function("window.studio && window.studio.hello !== null", timeout=30000)
    page.click("#calibration summary")
    return browser, page, errors
