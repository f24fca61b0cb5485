"""On the robot's code path (``make_position_source("camera", ...)`` + ``run_on_robot``, as ``mini dms
run`` does) the detector processes the camera's frames at the camera's rate, not one per tick."""

from __future__ import annotations

import dataclasses

import pytest

from dms.perception import PerceptionParams, UserDetector
from dms.run import run_on_robot
from dms.sources import make_position_source
from mini_hw.clock import SimulatedClock
from mini_hw.robot import Robot


def test_every_frame_of_a_30_fps_camera_is_processed(fake_robot: Robot, sim_clock: SimulatedClock) -> None:
    detector = make_position_source("camera", fake_robot, sim_clock)
    assert isinstance(detector, UserDetector)
    assert detector.params.movement.mask_max == PerceptionParams().movement.mask_max
    run_on_robot(fake_robot, detector, duration_s=2.0)
    # 2 s of a 30 fps camera (the last tick's idle time included), not 2 frames
    assert 58 <= detector.stats.frames <= 63, detector.stats
    assert detector.stats.dropped_frames <= 3
    assert "body and face" in detector.health().detail


def test_a_configured_rate_adapts_the_frame_counted_settings(fake_robot: Robot, sim_clock: SimulatedClock) -> None:
    params = PerceptionParams(frame_rate_hz=10.0)
    detector = make_position_source("camera", fake_robot, sim_clock, perception_params=params)
    assert isinstance(detector, UserDetector)
    assert detector.params.movement.mask_max == round(PerceptionParams().movement.mask_max / 3)
    run_on_robot(fake_robot, detector, duration_s=3.0)
    assert 29 <= detector.stats.frames <= 32, detector.stats


def test_a_colour_only_camera_gets_faces_only_and_says_so(fake_robot: Robot, sim_clock: SimulatedClock) -> None:
    camera = fake_robot.camera
    camera._info = dataclasses.replace(camera.info, has_depth=False)  # type: ignore[attr-defined]
    detector = make_position_source("camera", fake_robot, sim_clock)
    assert isinstance(detector, UserDetector)
    detector.run_until(sim_clock.now() + 0.5)
    assert detector.stats.frames >= 14 and detector.stats.body_frames == 0
    assert detector.health().detail.startswith("faces only (the camera has no depth)")


def test_negative_rates_are_refused() -> None:
    with pytest.raises(ValueError, match="frame_rate_hz must be >= 0"):
        PerceptionParams(frame_rate_hz=-1.0)
