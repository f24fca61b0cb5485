"""Behaviour of the fakes beyond the contract: recording, injection, faults, timing."""

from __future__ import annotations

import numpy as np
import pytest

from hal_fakes import FakeCamera, FakeEyes, FakeServos, FakeSpeaker, FakeTablet, FakeTouchSensors
from hal_fakes.servos import FakeServoParams
from mini_hw import (
    DeviceDisconnectedError,
    DeviceInitError,
    DeviceTimeoutError,
    InvalidCommandError,
    SimulatedClock,
)
from mini_hw.devices import RGB, Expression


@pytest.fixture
def clock() -> SimulatedClock:
    return SimulatedClock()


def test_commands_are_recorded_with_clock_time(clock: SimulatedClock) -> None:
    with FakeSpeaker(clock=clock) as speaker:
        clock.advance(2.5)
        speaker.say("hola", "es")
        clock.advance(1.0)
        speaker.play("snore")
        assert [(c.t, c.name) for c in speaker.commands.since(1.0)] == [(2.5, "say"), (3.5, "play")]
        assert speaker.said == [(2.5, "hola", "es")]
        assert speaker.played == [(3.5, "snore")]


@pytest.mark.parametrize(("fault", "error"), [("timeout", DeviceTimeoutError), ("disconnect", DeviceDisconnectedError)])
def test_injected_faults_raise_what_drivers_raise(clock: SimulatedClock, fault: str, error: type) -> None:
    with FakeServos(clock=clock) as servos:
        servos.inject_fault(fault)  # type: ignore[arg-type]
        with pytest.raises(error, match="servos"):
            servos.positions()
        assert not servos.health().ok
        assert servos.poll_faults()[0].error is not None
        servos.clear_fault()
        assert servos.positions()
        assert servos.poll_faults()[0].recovered


def test_timeout_is_a_builtin_timeout_error(clock: SimulatedClock) -> None:
    with FakeCamera(clock=clock) as camera:
        camera.inject_fault("timeout")
        with pytest.raises(TimeoutError):
            camera.read(timeout=0.1)


def test_fault_from_config_prevents_open(clock: SimulatedClock) -> None:
    servos = FakeServos(FakeServoParams(fault="disconnect"), clock=clock)
    with pytest.raises(DeviceInitError, match="servos"):
        servos.open()


def test_frozen_servo_feedback(clock: SimulatedClock) -> None:
    with FakeServos(clock=clock) as servos:
        servos.inject_fault("frozen")
        before = servos.positions()
        servos.move({"base": 60.0})
        clock.advance(3.0)
        assert servos.positions() == before
        servos.clear_fault()
        assert servos.positions()["base"] == pytest.approx(60.0)


def test_servos_move_at_the_commanded_speed(clock: SimulatedClock) -> None:
    with FakeServos(clock=clock) as servos:
        servos.move({"base": 30.0}, speed_dps=10.0)
        clock.advance(1.0)
        assert servos.positions()["base"] == pytest.approx(10.0)
        clock.advance(10.0)
        assert servos.positions()["base"] == pytest.approx(30.0)
        servos.set_torque(False, ["base"])
        servos.move({"base": -30.0})
        clock.advance(10.0)
        assert servos.positions()["base"] == pytest.approx(30.0), "a joint without torque moved"


def test_camera_is_paced_by_the_clock(clock: SimulatedClock) -> None:
    with FakeCamera(clock=clock) as camera:
        first = camera.read()
        second = camera.read()
        assert second.frame_number == first.frame_number + 1
        assert second.timestamp - first.timestamp == pytest.approx(1 / 30)
        clock.advance(1.0)
        third = camera.read()
        assert third.frame_number - second.frame_number >= 29, "a slow reader must see dropped frames"
        with pytest.raises(DeviceTimeoutError):
            camera.read(timeout=0.0)


def test_camera_frames_pushed_and_rendered(clock: SimulatedClock) -> None:
    with FakeCamera(clock=clock) as camera:
        depth = np.full((240, 320), 500, np.uint16)
        camera.push_frame(depth=depth)
        assert (camera.read().depth == 500).all()
        calls: list[int] = []

        def source(t: float, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            calls.append(n)
            return (
                np.full((720, 1280, 3), 7, np.uint8),
                np.zeros((240, 320), np.uint16),
                np.zeros((240, 320), np.uint16),
            )

        camera.set_frame_source(source)
        assert camera.read().color[0, 0, 0] == 7
        assert calls


def test_camera_rejects_a_source_of_the_wrong_shape(clock: SimulatedClock) -> None:
    from mini_hw import FrameError

    with FakeCamera(clock=clock) as camera:
        camera.push_frame(depth=np.zeros((10, 10), np.uint16))
        with pytest.raises(FrameError, match=r"depth has shape \(10, 10\), expected \(240, 320\)"):
            camera.read()


def test_touch_events_and_unknown_pad(clock: SimulatedClock) -> None:
    with FakeTouchSensors(clock=clock) as touch:
        touch.tap("belly")
        assert [(e.pad, e.touched) for e in touch.poll_events()] == [("belly", True), ("belly", False)]
        with pytest.raises(InvalidCommandError, match="unknown pad 'tail'"):
            touch.touch("tail")


def test_tablet_choice_needs_a_menu(clock: SimulatedClock) -> None:
    with FakeTablet(clock=clock) as tablet:
        tablet.show_text("hi")
        with pytest.raises(InvalidCommandError, match="nothing to choose"):
            tablet.choose(0)
        tablet.show_menu("?", ["a", "b"])
        with pytest.raises(InvalidCommandError, match="option 5"):
            tablet.choose(5)
        assert [s.content_id for s in tablet.history] == [1, 2]


def test_eyes_render_into_framebuffers(clock: SimulatedClock) -> None:
    with FakeEyes(clock=clock) as eyes:
        eyes.show(Expression.OPEN)
        open_px = eyes.framebuffer("left")
        assert (open_px[64, 64] == 0).all() and (open_px[64, 20] == 255).all()  # pupil, white
        eyes.show(Expression.CLOSED)
        closed = eyes.framebuffer("left")
        assert closed[64, 64].tolist() == [255, 255, 255] and closed[30, 64].tolist() == [0, 0, 0]
        from mini_hw.devices import Circle

        eyes.draw("right", [Circle(10, 10, 3, RGB(255, 0, 0))])
        assert eyes.framebuffer("right")[10, 10].tolist() == [255, 0, 0]


def test_speaker_busy_for_the_length_of_the_text(clock: SimulatedClock) -> None:
    with FakeSpeaker(clock=clock) as speaker:
        speaker.say(" ".join(["word"] * 10))  # 10 words at 150 wpm = 4 s
        clock.advance(3.9)
        assert speaker.is_busy
        clock.advance(0.2)
        assert not speaker.is_busy


def test_wait_until_still_uses_the_clock_and_times_out(clock: SimulatedClock) -> None:
    with FakeServos(clock=clock) as servos:
        servos.move({"base": 60.0}, speed_dps=10.0)
        with pytest.raises(DeviceTimeoutError, match="still moving after 1.0 s"):
            servos.wait_until_still(timeout=1.0)
        servos.wait_until_still(timeout=10.0)
        assert servos.positions()["base"] == pytest.approx(60.0)
        assert clock.now() == pytest.approx(6.0, abs=0.05)
