"""What the robot sees and what the detector makes of it, as pictures (``mini camera snapshot`` / ``view``).

:func:`pictures` draws one frame after the detector processed it: the colour image with the face
boxes, the depth map in false colour (near = red, far = blue, no reading = black) with the torso
candidate spans and the body's columns, and the IR / confidence image. :class:`LiveView` runs the
camera and the detector in a thread and serves those pictures and the frame rate on a small page,
on 127.0.0.1 by default and only to URLs that carry its secret token (it listens on a socket).
"""

from __future__ import annotations

import hmac
import json
import secrets
import threading
from collections import deque
from dataclasses import dataclass
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any
from urllib.parse import parse_qs, urlsplit

import cv2
import numpy as np
import numpy.typing as npt

from dms.perception import UserDetector
from mini_hw.clock import Clock
from mini_hw.devices.camera import RGBDFrame

Image = npt.NDArray[np.uint8]
PANEL_SIZE = (640, 480)


def false_colour(depth_mm: npt.NDArray[np.uint16], near_mm: int = 200, far_mm: int = 1500) -> Image:
    """Depth as a JET image: near red, far blue, no reading (0) black."""
    scaled = (np.clip(depth_mm.astype(np.float32), near_mm, far_mm) - near_mm) * (255.0 / (far_mm - near_mm))
    image = cv2.applyColorMap((255 - scaled).astype(np.uint8), cv2.COLORMAP_JET)
    image[depth_mm == 0] = 0
    return np.asarray(image, np.uint8)


def pictures(frame: RGBDFrame, detector: UserDetector) -> dict[str, Image]:
    """``{"color", "depth", "ir"}`` BGR images of ``frame`` with the detector's last results drawn on."""
    color = frame.color.copy()
    for x, y, w, h in detector.last_faces:
        cv2.rectangle(color, (x, y), (x + w, y + h), (0, 255, 0), 4)
    depth: Image = false_colour(frame.depth, detector.params.min_range_mm, detector.params.max_range_mm)
    candidates = detector.body.last_candidates
    if candidates is not None and len(candidates):
        for row, start, end in zip(candidates.rows, candidates.starts, candidates.ends, strict=True):
            cv2.line(depth, (int(start), int(row)), (int(end), int(row)), (255, 255, 255), 1)
        left, right = int(candidates.starts.min()), int(candidates.ends.max())
        for column in (left, right):
            cv2.line(depth, (column, 0), (column, depth.shape[0] - 1), (255, 255, 255), 1)
    depth = np.asarray(cv2.resize(depth, PANEL_SIZE, interpolation=cv2.INTER_NEAREST), np.uint8)
    confidence = frame.confidence.astype(np.float32)
    top = float(confidence.max()) or 1.0
    ir = cv2.cvtColor((confidence * (255.0 / top)).astype(np.uint8), cv2.COLOR_GRAY2BGR)
    ir = cv2.resize(ir, PANEL_SIZE, interpolation=cv2.INTER_NEAREST)
    body = "body" if detector.last_body else "no body"
    label = f"frame {frame.frame_number}: {len(detector.last_faces)} face(s), {body}"
    cv2.putText(color, label, (20, 50), cv2.FONT_HERSHEY_SIMPLEX, 1.4, (0, 255, 255), 3)
    return {"color": np.asarray(color, np.uint8), "depth": np.asarray(depth, np.uint8), "ir": np.asarray(ir, np.uint8)}


@dataclass
class ViewState:
    """The latest pictures (JPEG bytes) and counters, shared between the capture thread and the server."""

    jpegs: dict[str, bytes]
    frames: int = 0
    fps: float = 0.0
    summary: str = ""
    error: str = ""


PAGE = """<!doctype html><html><head><meta charset="utf-8"><title>Mini's camera</title>
<style>body{{background:#111;color:#eee;font-family:sans-serif}} img{{max-width:32%;margin:2px}}</style></head>
<body><h1>Mini's camera</h1><p id="stats">...</p>
<img id="color" alt="colour"><img id="depth" alt="depth"><img id="ir" alt="ir">
<script>
const token = {token};
async function tick() {{
  try {{
    const s = await (await fetch('/stats?token=' + token)).json();
    document.getElementById('stats').textContent =
      s.fps.toFixed(1) + ' fps, ' + s.frames + ' frames. ' + s.summary + ' ' + s.error;
    for (const name of ['color', 'depth', 'ir'])
      document.getElementById(name).src = '/' + name + '.jpg?token=' + token + '&n=' + s.frames;
  }} catch (e) {{ document.getElementById('stats').textContent = 'no answer: ' + e; }}
  setTimeout(tick, 200);
}}
tick();
</script></body></html>
"""


class LiveView:
    """The camera and the detector in a thread, their pictures on ``http://host:port/?token=...``."""

    def __init__(self, detector: UserDetector, clock: Clock, *, host: str = "127.0.0.1", port: int = 0) -> None:
        self.detector = detector
        self.clock = clock
        self.token = secrets.token_urlsafe(18)
        self.state = ViewState({})
        self._stamps: deque[float] = deque(maxlen=30)
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self.server = ThreadingHTTPServer((host, port), _handler(self))
        self.server.daemon_threads = True
        self._threads: list[threading.Thread] = []

    @property
    def url(self) -> str:
        host, port = self.server.server_address[:2]
        return f"http://{host!s}:{port}/?token={self.token}"

    def start(self) -> None:
        for target, name in ((self._capture, "camera-view-capture"), (self.server.serve_forever, "camera-view-http")):
            thread = threading.Thread(target=target, name=name, daemon=True)
            thread.start()
            self._threads.append(thread)

    def stop(self) -> None:
        self._stop.set()
        self.server.shutdown()
        self.server.server_close()
        for thread in self._threads:
            thread.join(timeout=5.0)

    def _capture(self) -> None:
        detector = self.detector
        while not self._stop.is_set():
            try:
                frame = detector.camera.read(timeout=1.0)
                detection = detector.process(frame)
                jpegs = {name: _jpeg(image) for name, image in pictures(frame, detector).items()}
            except Exception as exc:  # a camera fault or a bad frame: shown on the page, the view goes on
                with self._lock:
                    self.state.error = f"{type(exc).__name__}: {exc}"
                self._stop.wait(0.2)
                continue
            self._stamps.append(self.clock.now())
            span = self._stamps[-1] - self._stamps[0]
            with self._lock:
                self.state.jpegs = jpegs
                self.state.frames += 1
                self.state.fps = (len(self._stamps) - 1) / span if span > 0 else 0.0
                self.state.summary = f"detector: {detection.value}"
                self.state.error = ""

    def snapshot(self) -> ViewState:
        with self._lock:
            state = self.state
            return ViewState(dict(state.jpegs), state.frames, state.fps, state.summary, state.error)


def _jpeg(image: Image) -> bytes:
    ok, data = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, 80])
    return bytes(data) if ok else b""


def _handler(view: LiveView) -> type[BaseHTTPRequestHandler]:
    class Handler(BaseHTTPRequestHandler):
        def log_message(self, format: str, *args: Any) -> None:  # noqa: A002 - http.server's name
            """Quiet: the terminal shows the URL and the fps, not every request."""

        def _send(self, status: HTTPStatus, body: bytes, content_type: str) -> None:
            self.send_response(status)
            self.send_header("Content-Type", content_type)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.wfile.write(body)

        def do_GET(self) -> None:  # noqa: N802 - http.server's name
            url = urlsplit(self.path)
            token = parse_qs(url.query).get("token", [""])[0]
            if not hmac.compare_digest(token.encode(), view.token.encode()):
                self._send(HTTPStatus.FORBIDDEN, b"forbidden: this URL needs the token mini camera view printed\n",
                           "text/plain")
                return
            state = view.snapshot()
            if url.path == "/":
                page = PAGE.format(token=json.dumps(view.token)).encode()
                self._send(HTTPStatus.OK, page, "text/html; charset=utf-8")
            elif url.path == "/stats":
                stats = {"frames": state.frames, "fps": state.fps, "summary": state.summary, "error": state.error}
                self._send(HTTPStatus.OK, json.dumps(stats).encode(), "application/json")
            elif url.path.removesuffix(".jpg").lstrip("/") in state.jpegs:
                self._send(HTTPStatus.OK, state.jpegs[url.path.removesuffix(".jpg").lstrip("/")], "image/jpeg")
            else:
                self._send(HTTPStatus.NOT_FOUND, b"not found\n", "text/plain")

    return Handler
