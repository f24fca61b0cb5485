"""``camera.replay`` plays the frames of a recording into anything that reads a camera."""

from __future__ import annotations

from pathlib import Path

import pytest

from dms.perception import UserDetector
from drivers.replay.camera import protobuf_class
from mini_hw.cli import main
from mini_hw.clock import SimulatedClock
from mini_hw.config import parse_config
from mini_hw.errors import DeviceInitError, DeviceTimeoutError
from mini_hw.recording import read_raw_topics

SHORT = "[[dms.phases]]\nname = 'exploration_1'\nduration_min = 1\nalpha = 0.8\ntemperature = 100\n"


@pytest.fixture(scope="module")
def camera_recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("cam")
    (d / "short.toml").write_text(SHORT)
    rc = main(["sim", "paper", "--perception", "camera", "--config", str(d / "short.toml"), "--out", str(d / "o"),
               "--record", str(d / "cam.mcap"), "--camera-rate", "0.5", "--quiet", "--no-plot"])  # fmt: skip
    assert rc == 0
    return d / "cam.mcap"


def _camera(path: Path, clock: SimulatedClock) -> object:
    cfg = parse_config({"camera": {"driver": "replay", "file": str(path)}})
    dev = cfg.devices["camera"]
    return dev.driver_class(dev.params, clock=clock, name="camera")


def test_recorded_frames_come_back_at_their_times(camera_recording: Path) -> None:
    detections = read_raw_topics(camera_recording, ["/perception/detections"])
    assert len(detections) == 60 and detections[0].schema_name == "foxglove.ImageAnnotations"
    decoded = protobuf_class(detections[-1]).FromString(detections[-1].data)
    assert {kv.key for kv in decoded.metadata} == {"detection", "body", "body_columns"}
    clock = SimulatedClock()
    camera = _camera(camera_recording, clock)
    with camera:  # type: ignore[attr-defined]
        assert camera.info.color_size == (1280, 720) and camera.info.depth_size == (320, 240)  # type: ignore[attr-defined]
        detector = UserDetector(camera, clock=clock)  # type: ignore[arg-type]
        stamps = []
        for t in range(0, 60, 2):
            clock.set(float(t))
            frame = camera.read(timeout=0)  # type: ignore[attr-defined]
            stamps.append(frame.timestamp)
            detector.process(frame)
        assert stamps == [float(t) for t in range(0, 60, 2)]  # 0.5 frame per second of clock time
        assert detector.stats.frames == 30 and detector.stats.bad_frames == 0
        with pytest.raises(DeviceTimeoutError):
            camera.read(timeout=0)  # type: ignore[attr-defined]


def test_a_recording_without_frames_fails_open_in_one_line(tmp_path: Path) -> None:
    (tmp_path / "short.toml").write_text(SHORT)
    assert main(["sim", "paper", "--config", str(tmp_path / "short.toml"), "--out", str(tmp_path / "o"),
                 "--record", str(tmp_path / "r.mcap"), "--quiet", "--no-plot"]) == 0  # fmt: skip
    with pytest.raises(DeviceInitError, match="no recorded camera frame"):
        _camera(tmp_path / "r.mcap", SimulatedClock()).open()  # type: ignore[attr-defined]
