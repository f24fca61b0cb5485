"""Behaviour of the fakes beyond the contract: recording, injection, faults, timing."""

from __future__ import annotations

import os
import sys
import threading

import numpy as np
import pytest

from hal_fakes import FakeCamera, FakeEyes, FakeLeds, FakeServos, FakeSpeaker, FakeTablet, FakeTouchSensors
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


# -- strictness: the fakes refuse what the real drivers refuse, through the interface ------------


def test_the_issue_examples_are_refused_as_the_real_drivers_refuse_them(clock: SimulatedClock) -> None:
    from mini_hw import InvalidArgumentTypeError
    from mini_hw.devices import TextContent

    with FakeLeds(clock=clock) as leds:
        for colour in ("red", "#ff0000"):
            with pytest.raises(InvalidArgumentTypeError, match="heart colour must be an RGB colour"):
                leds.set_heart(colour)  # type: ignore[arg-type]
        assert leds.state().heart == RGB(0, 0, 0) and leds.commands.filter("set_heart") == []
    with FakeTablet(clock=clock) as tablet:
        with pytest.raises(InvalidArgumentTypeError, match="TextContent.text must be a string, got int 123"):
            tablet.show(TextContent(123))  # type: ignore[arg-type]
        assert tablet.content_id == 0 and tablet.history == []
    with FakeSpeaker(clock=clock) as speaker:
        with pytest.raises(InvalidCommandError, match="unknown language 'fr'"):
            speaker.say("Bonjour", "fr")
        with pytest.raises(InvalidCommandError, match="unknown sound 'purr' \\(known: 'snore'\\)"):
            speaker.play("purr")
        assert speaker.said == [] and speaker.played == []


def test_fake_speaker_capabilities_are_configurable(clock: SimulatedClock) -> None:
    from hal_fakes.speaker import FakeSpeakerParams

    params = FakeSpeakerParams(languages=("en", "fr"), sound_durations={"purr": 1.0, "snore": 3.0})
    with FakeSpeaker(params, clock=clock) as speaker:
        assert (speaker.info.languages, speaker.info.default_language) == (("en", "fr"), "en")
        assert speaker.info.sounds == ("purr", "snore")
        speaker.say("Bonjour", "fr")
        speaker.play("purr")
        assert speaker.is_busy
        clock.advance(1.0)
        assert not speaker.is_busy
        with pytest.raises(InvalidCommandError, match="unknown language 'es'"):
            speaker.say("hola", "es")


def test_fake_tablet_without_video_refuses_videos(clock: SimulatedClock) -> None:
    from hal_fakes.tablet import FakeTabletParams
    from mini_hw import NotSupportedError

    params = FakeTabletParams(media_types={"image": (".png",)}, max_options=2)
    with FakeTablet(params, clock=clock) as tablet:
        assert tablet.info.media_kinds == ("image",)
        with pytest.raises(NotSupportedError, match="this tablet shows no videos"):
            tablet.show_video("intro.mp4")
        with pytest.raises(InvalidCommandError, match="shows images of the types .png"):
            tablet.show_image("cat.jpg")
        with pytest.raises(InvalidCommandError, match="at most 2 fit"):
            tablet.show_menu("Pick", ["a", "b", "c"])
        assert tablet.show_image("cat.png") == 1
    with pytest.raises(ValueError, match="unknown media kinds"):
        FakeTabletParams(media_types={"hologram": (".holo",)})


def test_fake_injection_methods_refuse_bad_arguments(clock: SimulatedClock) -> None:
    from mini_hw import InvalidArgumentTypeError

    with FakeTouchSensors(clock=clock) as touch, pytest.raises(InvalidArgumentTypeError):
        touch.touch(["head"])  # type: ignore[arg-type]
    with FakeEyes(clock=clock) as eyes, pytest.raises(InvalidCommandError, match="eye must be 'left' or 'right'"):
        eyes.framebuffer("middle")  # type: ignore[arg-type]
    with FakeTablet(clock=clock) as tablet:
        tablet.show_menu("Pick", ["a", "b"])
        with pytest.raises(InvalidArgumentTypeError):
            tablet.choose(True)
        with pytest.raises(InvalidCommandError):
            tablet.touch_at(float("nan"), 0.5)
        with pytest.raises(InvalidArgumentTypeError):
            tablet.touch_at("0.5", 0.5)  # type: ignore[arg-type]
        assert tablet.poll_events() == []


class _OverlapDetectingLeds(FakeLeds):
    """Fake LEDs whose hooks notice when two of them run at the same time."""

    def __init__(self) -> None:
        super().__init__(clock=SimulatedClock())
        self.inside = 0
        self.overlaps = 0
        self.guard = threading.Lock()

    def _hook(self) -> None:
        with self.guard:
            self.inside += 1
            self.overlaps += self.inside > 1
        os.sched_yield()  # hand the CPU to the other writers while "talking to the board"
        with self.guard:
            self.inside -= 1

    def _set_heart(self, color: RGB, bpm: float) -> None:
        self._hook()
        super()._set_heart(color, bpm)

    def _set_mouth(self, level: int, color: RGB) -> None:
        self._hook()
        super()._set_mouth(level, color)


def test_leds_interface_serialises_every_driver_and_keeps_state_and_hardware_equal() -> None:
    """The speaker's mouth worker and a behaviour write at once: the lock is in the interface, so
    no driver hook ever runs concurrently with another and the state is what the hardware got."""
    leds = _OverlapDetectingLeds()
    leds.open()
    reds = [RGB(i, 0, 0) for i in range(200)]
    mouth = threading.Thread(target=lambda: [leds.set_mouth(i % 9) for i in range(200)])
    heart = threading.Thread(target=lambda: [leds.set_heart(c, 60.0) for c in reds])
    old = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)  # switch threads as often as possible
    try:
        mouth.start()
        heart.start()
        mouth.join(timeout=60)
        heart.join(timeout=60)
    finally:
        sys.setswitchinterval(old)
    assert not mouth.is_alive() and not heart.is_alive()
    assert leds.overlaps == 0
    state = leds.state()
    last_mouth, last_heart = leds.commands.last("set_mouth"), leds.commands.last("set_heart")
    assert last_mouth is not None and last_heart is not None
    assert (
        (state.mouth_level, state.heart) == (last_mouth.args["level"], last_heart.args["color"]) == (199 % 9, reds[-1])
    )
    leds.close()
