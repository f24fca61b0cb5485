"""Web tablet benchmark: how fast a new screen reaches the browser and a tap reaches the driver.

Run by hand (not a test); needs Debian's chromium and chromium-driver, and selenium::

    python benchmarks/bench_tablet.py [--screens 200] [--posts 1000]

- show -> render: ``show_text`` on the robot until the page's ``<body data-version>`` says it is
  drawn, in a real headless Chromium; measured by polling the page through WebDriver, so each
  sample includes up to one WebDriver round trip (printed separately as the baseline).
- click -> event: a WebDriver click on an option until the driver has queued the choice (the
  duration of the WebDriver ``click()`` call alone is printed too: most of it is WebDriver's).
- POST -> event: ``POST /api/touch`` from urllib (no browser), one at a time: the server's own cost.
"""

from __future__ import annotations

import argparse
import json
import platform
import shutil
import statistics
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from drivers.tablet.web import WebTablet, WebTabletParams  # noqa: E402
from tests.drivers.tablet.conftest import CHROMEDRIVER, CHROMIUM, CHROMIUM_FLAGS  # noqa: E402


def summary(name: str, samples: list[float]) -> None:
    ms = sorted(s * 1000 for s in samples)
    p95 = ms[int(0.95 * (len(ms) - 1))]
    print(f"{name:28s} n={len(ms):5d}  median {statistics.median(ms):7.2f} ms  p95 {p95:7.2f} ms  max {ms[-1]:7.2f} ms")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--screens", type=int, default=200)
    ap.add_argument("--posts", type=int, default=1000)
    args = ap.parse_args()

    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.by import By

    print(f"python {platform.python_version()}, {platform.machine()}, {platform.system()}")
    media = tempfile.mkdtemp(prefix="bench-tablet-")
    profile = tempfile.mkdtemp(prefix="bench-tablet-chromium-")
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in [*CHROMIUM_FLAGS, f"--user-data-dir={profile}"]:
        options.add_argument(flag)
    browser = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    print(f"chromium {browser.capabilities.get('browserVersion')}")
    tablet = WebTablet(WebTabletParams(port=0, media_dir=media))
    tablet.open()
    try:
        browser.get(tablet.url)

        def rendered() -> str:
            return str(browser.execute_script("return document.body.dataset.version"))

        baseline = []
        for _ in range(100):
            t0 = time.perf_counter()
            rendered()
            baseline.append(time.perf_counter() - t0)
        summary("WebDriver round trip", baseline)

        render = []
        for i in range(args.screens):
            t0 = time.perf_counter()
            tablet.show_text(f"screen {i}")
            want = str(tablet.screen_version)
            while rendered() != want:
                if time.perf_counter() - t0 > 10:
                    raise SystemExit(f"screen {i} not rendered within 10 s")
            render.append(time.perf_counter() - t0)
        summary("show -> render", render)

        clicks, click_calls = [], []
        for i in range(min(args.screens, 100)):
            tablet.show_menu(f"menu {i}", ["a", "b"])
            want = str(tablet.screen_version)
            while rendered() != want:
                pass
            button = browser.find_element(By.CSS_SELECTOR, 'button.option[data-index="1"]')
            t0 = time.perf_counter()
            button.click()
            click_calls.append(time.perf_counter() - t0)
            while tablet.queued_events == 0:
                if time.perf_counter() - t0 > 10:
                    raise SystemExit("click not delivered within 10 s")
            clicks.append(time.perf_counter() - t0)
            tablet.poll_events()
        summary("WebDriver click() call", click_calls)
        summary("click -> event", clicks)

        cid = tablet.show_text("touch")
        body = json.dumps({"content_id": cid, "x": 0.5, "y": 0.5}).encode()
        posts = []
        for _ in range(args.posts):
            t0 = time.perf_counter()
            req = urllib.request.Request(
                tablet.base_url + "api/touch", data=body, method="POST", headers={"X-Mini-Token": tablet.token}
            )
            urllib.request.urlopen(req, timeout=10).read()
            posts.append(time.perf_counter() - t0)
        assert len(tablet.poll_events()) == args.posts
        summary("POST /api/touch -> event", posts)
        print(f"requests refused: {tablet.rejected_requests}")
    finally:
        tablet.close()
        browser.quit()
        shutil.rmtree(profile, ignore_errors=True)
        shutil.rmtree(media, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
