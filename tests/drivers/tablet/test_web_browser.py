"""The web tablet in a real headless Chromium: the contract suite with real clicks, a screenshot
of the question screen, touches, media and reconnection.

One browser for the module (the ``browser`` fixture); every wait is a bounded ``WebDriverWait``.
"""

from __future__ import annotations

import os
import socket
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from drivers.tablet.web import WebTablet, WebTabletParams
from mini_hw.devices.tablet import TabletEventKind
from mini_hw.testing.contract import TabletContract
from tests.drivers.tablet.conftest import missing_browser, write_png

pytestmark = pytest.mark.skipif(missing_browser() is not None, reason=str(missing_browser()))

WAIT_S = 10.0


def _wait(browser: Any, condition: Any, what: str) -> Any:
    from selenium.webdriver.support.wait import WebDriverWait

    return WebDriverWait(browser, WAIT_S, poll_frequency=0.02).until(condition, message=f"timed out waiting for {what}")


def wait_rendered(browser: Any, tablet: WebTablet) -> None:
    """Wait until the page shows the tablet's current screen."""
    version = str(tablet.screen_version)
    _wait(
        browser,
        lambda d: d.execute_script("return document.body.dataset.version") == version,
        f"the page to render screen version {version}",
    )


def wait_events(browser: Any, tablet: WebTablet, n: int = 1) -> None:
    _wait(browser, lambda _d: tablet.queued_events >= n, f"{n} event(s) to reach the driver")


class BrowserWebTablet(WebTablet):
    """A WebTablet whose open() also points the test's browser at it, as the tablet's kiosk
    browser would be on the robot, and waits until the page is connected."""

    browser: Any = None

    def _open(self) -> None:
        super()._open()
        self.browser.get(self.url)
        _wait(
            self.browser,
            lambda d: d.execute_script("return document.body.dataset.connected") == "true",
            "the page to connect",
        )
        wait_rendered(self.browser, self)


class TestWebTabletContractInBrowser(TabletContract):
    @pytest.fixture(autouse=True)
    def _setup(self, browser: Any, media_dir: Path) -> None:
        self.browser = browser
        self.media_dir = media_dir

    def make_device(self) -> BrowserWebTablet:
        tablet = BrowserWebTablet(WebTabletParams(port=0, media_dir=str(self.media_dir)))
        tablet.browser = self.browser
        return tablet

    def choose(self, device: Any, index: int) -> None:
        from selenium.webdriver.common.by import By

        wait_rendered(self.browser, device)
        button = self.browser.find_element(By.CSS_SELECTOR, f'button.option[data-index="{index}"]')
        button.click()

    def wait_for_events(self, device: Any) -> None:
        wait_events(self.browser, device)


@pytest.fixture
def tablet(browser: Any, media_dir: Path) -> Iterator[BrowserWebTablet]:
    t = BrowserWebTablet(WebTabletParams(port=0, media_dir=str(media_dir), title="Mini test"))
    t.browser = browser
    t.open()
    try:
        yield t
    finally:
        t.close()


def _screenshot(browser: Any) -> np.ndarray:
    png = np.frombuffer(browser.get_screenshot_as_png(), np.uint8)
    bgr = cv2.imdecode(png, cv2.IMREAD_COLOR)
    assert bgr is not None
    return bgr[:, :, ::-1]  # RGB


def _crop(img: np.ndarray, el: Any) -> np.ndarray:
    r = el.rect
    x0, y0 = int(r["x"]), int(r["y"])
    return img[y0 : y0 + int(r["height"]), x0 : x0 + int(r["width"])]


def test_question_screen_screenshot(browser: Any, tablet: BrowserWebTablet) -> None:
    from selenium.webdriver.common.by import By

    tablet.show_question("¿Cuánto es 2 + 2?", ["3", "4", "cinco"], correct=1)
    wait_rendered(browser, tablet)
    assert browser.title == "Mini test"
    prompt = browser.find_element(By.CSS_SELECTOR, ".prompt")
    buttons = browser.find_elements(By.CSS_SELECTOR, "button.option")
    assert prompt.is_displayed() and prompt.text == "¿Cuánto es 2 + 2?"
    assert [b.text for b in buttons] == ["3", "4", "cinco"]
    assert all(b.is_displayed() for b in buttons)
    img = _screenshot(browser)
    if os.environ.get("MINI_TABLET_SCREENSHOT"):
        cv2.imwrite(os.environ["MINI_TABLET_SCREENSHOT"], img[:, :, ::-1])
    height, width = img.shape[:2]
    for b in buttons:
        r = b.rect
        assert r["x"] >= 0 and r["x"] + r["width"] <= width and r["y"] >= 0 and r["y"] + r["height"] <= height
        patch = _crop(img, b).astype(int)
        h, w = patch.shape[:2]
        inner = patch[h // 4 : 3 * h // 4, w // 4 : 3 * w // 4].reshape(-1, 3)  # clear of the rounded corners
        blue = np.all(np.abs(inner - [0x15, 0x65, 0xC0]) <= 8, axis=1).mean()
        white = np.all(inner >= 220, axis=1).mean()
        assert blue > 0.5, f"button {b.text!r} is not drawn in the button colour ({blue:.0%})"
        assert white > 0.01, f"button {b.text!r} has no visible label ({white:.1%} light pixels)"
    text = _crop(img, prompt).reshape(-1, 3).astype(int)
    assert np.all(text <= 80, axis=1).mean() > 0.01, "the question text is not drawn"
    # Outside the content: the page background.
    assert np.all(np.abs(img[5, 5].astype(int) - [0xFA, 0xFA, 0xFA]) <= 3)
    # No answer leaks to the page.
    assert "correct" not in browser.execute_script("return document.documentElement.outerHTML")


def test_click_marks_the_option_and_sends_one_choice(browser: Any, tablet: BrowserWebTablet) -> None:
    from selenium.webdriver.common.by import By

    cid = tablet.show_menu("Pick a game", ["quiz", "memory"])
    wait_rendered(browser, tablet)
    button = browser.find_element(By.CSS_SELECTOR, 'button.option[data-index="1"]')
    button.click()
    wait_events(browser, tablet)
    (event,) = tablet.poll_events()
    assert (event.kind, event.choice, event.choice_text, event.content_id) == (TabletEventKind.CHOICE, 1, "memory", cid)
    assert "chosen" in (button.get_attribute("class") or "")


def test_touch_outside_options_gives_normalised_position(browser: Any, tablet: BrowserWebTablet) -> None:
    from selenium.webdriver.common.action_chains import ActionChains

    cid = tablet.show_text("Tócame")
    wait_rendered(browser, tablet)
    width, height = browser.execute_script("return [window.innerWidth, window.innerHeight]")
    ActionChains(browser).move_by_offset(0, 0).perform()  # to the viewport origin
    ActionChains(browser).move_by_offset(int(width * 0.25), int(height * 0.75)).click().perform()
    wait_events(browser, tablet)
    events = tablet.poll_events()
    assert [e.kind for e in events] == [TabletEventKind.TOUCH]
    assert events[0].content_id == cid
    assert events[0].x == pytest.approx(0.25, abs=0.01) and events[0].y == pytest.approx(0.75, abs=0.01)
    ActionChains(browser).reset_actions()


def test_image_is_served_and_drawn(browser: Any, tablet: BrowserWebTablet, media_dir: Path) -> None:
    from selenium.webdriver.common.by import By

    write_png(media_dir / "green.png", color=(40, 180, 90), size=(64, 48))
    tablet.show_image("green.png")
    wait_rendered(browser, tablet)
    img_el = browser.find_element(By.CSS_SELECTOR, "img.media")
    _wait(
        browser,
        lambda d: d.execute_script("return arguments[0].complete && arguments[0].naturalWidth", img_el) == 64,
        "the image to load",
    )
    shot = _screenshot(browser)
    r = img_el.rect
    centre = shot[int(r["y"] + r["height"] / 2), int(r["x"] + r["width"] / 2)].astype(int)
    assert np.all(np.abs(centre - [40, 180, 90]) <= 6), centre


def test_video_loads(browser: Any, tablet: BrowserWebTablet, media_dir: Path) -> None:
    from selenium.webdriver.common.by import By

    writer = cv2.VideoWriter(str(media_dir / "clip.webm"), cv2.VideoWriter_fourcc(*"VP80"), 10, (64, 48))
    if not writer.isOpened():
        pytest.skip("this OpenCV cannot write VP8 WebM")
    for i in range(10):
        writer.write(np.full((48, 64, 3), (i * 20, 100, 200), np.uint8))
    writer.release()
    tablet.show_video("clip.webm", loop=True)
    wait_rendered(browser, tablet)
    video = browser.find_element(By.CSS_SELECTOR, "video.media")
    _wait(browser, lambda d: d.execute_script("return arguments[0].readyState", video) >= 1, "the video's metadata")
    assert browser.execute_script("return [arguments[0].videoWidth, arguments[0].loop]", video) == [64, True]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_page_reconnects_after_the_robot_restarts(browser: Any, media_dir: Path) -> None:
    port = _free_port()
    token = "kiosk-token-kept-in-token-file"  # as with token_file: the same across restarts
    first = BrowserWebTablet(WebTabletParams(port=port, media_dir=str(media_dir), token=token))
    first.browser = browser
    first.open()
    first.show_text("before")
    wait_rendered(browser, first)
    first.close()
    _wait(
        browser,
        lambda d: d.execute_script("return document.body.dataset.connected") == "false",
        "the page to notice the robot is gone",
    )
    second = WebTablet(WebTabletParams(port=port, media_dir=str(media_dir), token=token))  # the page retries
    second.open()
    try:
        cid = second.show_question("after?", ["yes", "no"])
        _wait(
            browser,
            lambda d: (
                d.execute_script("return document.body.dataset.contentId") == str(cid)
                and d.execute_script("return document.body.dataset.kind") == "question"
            ),
            "the page to show the new screen",
        )
        assert second.health().ok, second.health().detail
    finally:
        second.close()
