"""Attacks from another web page, in a real headless Chromium: nothing reaches the robot.

An "attacker" page is served from another port of the same machine (same site, other origin: as
a page on any server of the robot's Wi-Fi, or any web page the kiosk's user was lured to). It
tries what no CORS preflight stops (a ``text/plain`` POST in ``no-cors`` mode, even with the real
token in its URL), a POST with the token header (preflighted, so refused before it is sent), and
framing the tablet page. The robot must see none of it as a choice.
"""

from __future__ import annotations

import http.server
import json
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from drivers.tablet.web import WebTablet, WebTabletParams
from tests.drivers.tablet.conftest import missing_browser

pytestmark = pytest.mark.skipif(missing_browser() is not None, reason=str(missing_browser()))

WAIT_S = 10.0


def _wait(browser: Any, condition: Any, what: str) -> Any:
    from selenium.webdriver.support.wait import WebDriverWait

    return WebDriverWait(browser, WAIT_S, poll_frequency=0.02).until(condition, message=f"timed out waiting for {what}")


@pytest.fixture
def tablet(media_dir: Path) -> Iterator[WebTablet]:
    with WebTablet(WebTabletParams(port=0, media_dir=str(media_dir))) as t:
        assert isinstance(t, WebTablet)
        yield t


@pytest.fixture
def attacker() -> Iterator[tuple[str, dict[str, str]]]:
    """A server on another port; ``pages[path] = html`` sets what it serves."""
    pages: dict[str, str] = {}

    class Handler(http.server.BaseHTTPRequestHandler):
        def do_GET(self) -> None:
            body = pages.get(self.path, "").encode()
            self.send_response(200 if body else 404)
            self.send_header("Content-Type", "text/html; charset=utf-8")
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, format: str, *args: Any) -> None:  # noqa: A002
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}", pages
    finally:
        server.shutdown()
        server.server_close()


def test_a_cross_origin_text_plain_post_never_reaches_the_robot(
    browser: Any, tablet: WebTablet, attacker: tuple[str, dict[str, str]]
) -> None:
    origin, pages = attacker
    cid = tablet.show_question("¿Jugamos?", ["sí", "no"])
    body = json.dumps({"content_id": cid, "choice": 0})
    # the attacker is even given the real token, in the URL (a leaked link): the Origin check stops it
    targets = [tablet.base_url + "api/choice", tablet.url.replace("/?", "/api/choice?")]
    script = "".join(
        f"fetch({json.dumps(t)}, {{method: 'POST', mode: 'no-cors', headers: {{'Content-Type': 'text/plain'}},"
        f" body: {json.dumps(body)}}}).catch(() => {{}});"
        for t in targets
    )
    pages["/attack.html"] = f"<!doctype html><body><script>{script} document.title = 'sent';</script></body>"
    browser.get(origin + "/attack.html")
    _wait(browser, lambda _d: tablet.rejected_requests >= 2, "both forged posts to reach the server")
    assert tablet.queued_events == 0 and tablet.poll_events() == []
    assert f"requests from {origin!r} are not allowed" in tablet.last_rejection  # Chromium sent its Origin


def test_a_cross_origin_post_with_the_token_header_is_stopped_by_the_preflight(
    browser: Any, tablet: WebTablet, attacker: tuple[str, dict[str, str]]
) -> None:
    origin, pages = attacker
    cid = tablet.show_question("¿Jugamos?", ["sí", "no"])
    body = json.dumps({"content_id": cid, "choice": 1})
    pages["/attack.html"] = (
        "<!doctype html><body><script>"
        f"fetch({json.dumps(tablet.base_url + 'api/choice')}, {{method: 'POST', headers: "
        f"{{'Content-Type': 'application/json', 'X-Mini-Token': {json.dumps(tablet.token)}}}, "
        f"body: {json.dumps(body)}}})"
        ".then(() => { document.title = 'answered'; }, () => { document.title = 'blocked'; });"
        "</script></body>"
    )
    browser.get(origin + "/attack.html")
    _wait(browser, lambda d: d.title in ("answered", "blocked"), "the forged fetch to settle")
    assert browser.title == "blocked"
    assert tablet.queued_events == 0
    assert tablet.rejected_requests >= 1  # the OPTIONS preflight, refused


def test_the_tablet_page_cannot_be_framed(
    browser: Any, tablet: WebTablet, attacker: tuple[str, dict[str, str]]
) -> None:
    origin, pages = attacker
    tablet.show_question("¿Jugamos?", ["sí", "no"])
    pages["/frame.html"] = f'<!doctype html><body><iframe id="f" src="{tablet.url}"></iframe></body>'
    before = tablet.requests_in_progress
    browser.get(origin + "/frame.html")
    _wait(browser, lambda d: d.execute_script("return document.readyState") == "complete", "the page to load")
    # the frame's document is Chromium's error page, not the tablet: its script never polls
    browser.switch_to.frame(browser.find_element("id", "f"))
    try:
        assert browser.execute_script("return document.getElementById('screen')") is None
    finally:
        browser.switch_to.default_content()
    assert tablet.requests_in_progress == before
