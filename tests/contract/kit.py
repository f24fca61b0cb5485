"""Contract tests for every device interface (see the package docstring)."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from mini_hw.device import Device
from mini_hw.devices import (
    EYE_SIDES,
    JOINT_NAMES,
    RGB,
    Camera,
    Circle,
    Clear,
    Expression,
    Eyes,
    Leds,
    Line,
    Rectangle,
    Servos,
    Shape,
    Speaker,
    Tablet,
    TabletEventKind,
    TouchSensors,
    VoiceActivity,
    VoiceEventKind,
)
from mini_hw.errors import DeviceClosedError, HalError, InvalidCommandError, JointLimitError


class DeviceContract:
    """Lifecycle rules shared by every device."""

    interface: type[Device] = Device

    def make_device(self) -> Device:
        """Return a new, unopened device of the implementation under test."""
        raise NotImplementedError

    def advance(self, device: Device, seconds: float) -> None:
        """Let ``seconds`` of device time pass (simulated clocks jump, real ones wait)."""
        device.clock.sleep(seconds)

    @pytest.fixture
    def device(self) -> Iterator[Any]:
        dev = self.make_device()
        dev.open()
        try:
            yield dev
        finally:
            dev.close()

    def test_implements_interface(self) -> None:
        assert isinstance(self.make_device(), self.interface)

    def test_open_and_close_are_idempotent(self) -> None:
        dev = self.make_device()
        assert not dev.is_open
        dev.open()
        dev.open()
        assert dev.is_open
        dev.close()
        dev.close()
        assert not dev.is_open

    def test_healthy_when_open_and_not_when_closed(self) -> None:
        dev = self.make_device()
        with dev:
            assert dev.health().ok, dev.health().detail
        assert not dev.health().ok

    def test_context_manager_closes(self) -> None:
        dev = self.make_device()
        with dev as opened:
            assert opened is dev and dev.is_open
        assert not dev.is_open

    def test_reopen_after_close(self) -> None:
        dev = self.make_device()
        dev.open()
        dev.close()
        dev.open()
        assert dev.is_open and dev.health().ok
        dev.close()

    def test_errors_name_the_device(self) -> None:
        dev = self.make_device()
        with pytest.raises(HalError) as info:
            self.any_operation(dev)
        assert dev.name in str(info.value)

    def any_operation(self, device: Any) -> None:
        """One operation of the interface; called on a closed device it must raise."""
        raise NotImplementedError

    def test_operation_on_closed_device_raises(self) -> None:
        with pytest.raises(DeviceClosedError):
            self.any_operation(self.make_device())


class CameraContract(DeviceContract):
    interface = Camera

    def any_operation(self, device: Any) -> None:
        device.read(timeout=0.5)

    def test_frames_have_the_advertised_shapes_and_types(self, device: Camera) -> None:
        frame = device.read(timeout=2.0)
        cw, ch = device.info.color_size
        dw, dh = device.info.depth_size
        assert frame.color.shape == (ch, cw, 3) and frame.color.dtype == np.uint8
        assert frame.depth.shape == (dh, dw) and frame.depth.dtype == np.uint16
        assert frame.confidence.shape == (dh, dw) and frame.confidence.dtype == np.uint16

    def test_frames_carry_real_content(self, device: Camera) -> None:
        frame = device.read(timeout=2.0)
        assert frame.color.std() > 1.0, "the colour image is blank"
        assert np.count_nonzero(frame.depth) > 0, "the depth map has no valid reading"

    def test_frame_numbers_and_timestamps_increase(self, device: Camera) -> None:
        frames = [device.read(timeout=2.0) for _ in range(4)]
        numbers = [f.frame_number for f in frames]
        stamps = [f.timestamp for f in frames]
        assert numbers == sorted(set(numbers))
        assert stamps == sorted(stamps) and stamps[0] < stamps[-1]

    def test_info_matches_the_ds325(self, device: Camera) -> None:
        info = device.info
        assert info.depth_size == (320, 240)
        assert info.color_size == (1280, 720)
        assert info.fps > 0
        assert info.depth_range_mm[0] < info.depth_range_mm[1]


class TouchContract(DeviceContract):
    interface = TouchSensors

    def press(self, device: Any, pad: str) -> None:
        """Make the world touch ``pad`` (implementations drive their emulator or fake)."""
        raise NotImplementedError

    def release(self, device: Any, pad: str) -> None:
        raise NotImplementedError

    def wait_for_events(self, device: Any) -> None:
        """Give the implementation the time it needs to deliver the stimulus' events."""
        self.advance(device, 0.1)

    def any_operation(self, device: Any) -> None:
        device.state()

    def test_state_covers_every_pad(self, device: TouchSensors) -> None:
        state = device.state()
        assert set(state) == set(device.pads)
        assert not any(state.values())

    def test_touch_and_release_give_timestamped_events(self, device: TouchSensors) -> None:
        pad = device.pads[0]
        device.poll_events()
        before = device.clock.now()
        self.press(device, pad)
        self.wait_for_events(device)
        assert device.state()[pad] is True
        self.release(device, pad)
        self.wait_for_events(device)
        events = device.poll_events()
        assert [(e.pad, e.touched) for e in events] == [(pad, True), (pad, False)]
        assert before <= events[0].timestamp <= events[1].timestamp <= device.clock.now()
        assert device.state()[pad] is False
        assert device.poll_events() == []


class VoiceContract(DeviceContract):
    interface = VoiceActivity

    def start_speech(self, device: Any) -> None:
        raise NotImplementedError

    def end_speech(self, device: Any) -> None:
        raise NotImplementedError

    def wait_for_events(self, device: Any) -> None:
        self.advance(device, 0.1)

    def any_operation(self, device: Any) -> None:
        device.poll_events()

    def test_silent_at_start(self, device: VoiceActivity) -> None:
        assert device.is_speech is False

    def test_speech_segment_gives_start_and_end(self, device: VoiceActivity) -> None:
        device.poll_events()
        self.start_speech(device)
        self.wait_for_events(device)
        assert device.is_speech is True
        self.end_speech(device)
        self.wait_for_events(device)
        assert device.is_speech is False
        kinds = [e.kind for e in device.poll_events()]
        assert kinds == [VoiceEventKind.SPEECH_STARTED, VoiceEventKind.SPEECH_ENDED]


class LedsContract(DeviceContract):
    interface = Leds

    def any_operation(self, device: Any) -> None:
        device.set_heart(RGB(255, 0, 0), 60)

    def test_state_follows_commands(self, device: Leds) -> None:
        device.set_heart(RGB(255, 0, 0), 72)
        device.set_cheek("left", RGB(0, 255, 0))
        device.set_cheek("right", RGB(0, 0, 255))
        device.set_mouth(5, RGB(255, 255, 0))
        device.set_brightness(0.25)
        state = device.state()
        assert (state.heart, state.heart_bpm) == (RGB(255, 0, 0), 72)
        assert (state.left_cheek, state.right_cheek) == (RGB(0, 255, 0), RGB(0, 0, 255))
        assert (state.mouth_level, state.mouth_color) == (5, RGB(255, 255, 0))
        assert state.brightness == 0.25

    @pytest.mark.parametrize(
        "call",
        [
            lambda d: d.set_mouth(9),
            lambda d: d.set_mouth(-1),
            lambda d: d.set_brightness(1.5),
            lambda d: d.set_heart(RGB(1, 2, 3), -5),
            lambda d: d.set_cheek("middle", RGB(1, 2, 3)),
        ],
    )
    def test_out_of_range_is_rejected_and_changes_nothing(self, device: Leds, call: Any) -> None:
        before = device.state()
        with pytest.raises(InvalidCommandError):
            call(device)
        assert device.state() == before

    def test_all_off(self, device: Leds) -> None:
        device.set_mouth(8)
        device.all_off()
        assert device.state().mouth_level == 0 and device.state().heart == RGB(0, 0, 0)


class EyesContract(DeviceContract):
    interface = Eyes

    def any_operation(self, device: Any) -> None:
        device.show(Expression.OPEN)

    @pytest.mark.parametrize("expression", list(Expression))
    def test_every_expression_on_both_eyes(self, device: Eyes, expression: Expression) -> None:
        device.show(expression)
        assert all(device.expression(side) is expression for side in EYE_SIDES)

    def test_one_eye_only(self, device: Eyes) -> None:
        device.show("open")
        device.show("closed", eye="left")
        assert device.expression("left") is Expression.CLOSED
        assert device.expression("right") is Expression.OPEN

    def test_unknown_expression_is_rejected(self, device: Eyes) -> None:
        with pytest.raises(InvalidCommandError, match="unknown expression"):
            device.show("angry-ish")

    def test_draw_shapes(self, device: Eyes) -> None:
        white = RGB(255, 255, 255)
        shapes: list[Shape] = [
            Clear(),
            Circle(64, 64, 20, white),
            Rectangle(0, 0, 10, 10, white),
            Line(0, 127, 127, 0, white),
        ]
        device.draw("right", shapes)
        assert device.expression("right") is None

    def test_off_screen_shape_is_rejected(self, device: Eyes) -> None:
        with pytest.raises(InvalidCommandError, match="off the"):
            device.draw("left", [Circle(200, 64, 5, RGB(1, 1, 1))])


class ServosContract(DeviceContract):
    interface = Servos

    def sent_count(self, device: Any) -> int | None:
        """How many commands reached the hardware so far, if the implementation can tell."""
        return None

    def any_operation(self, device: Any) -> None:
        device.positions()

    def test_every_joint_is_known(self, device: Servos) -> None:
        assert set(device.joints) <= set(JOINT_NAMES)
        assert set(device.positions()) == set(device.joints)

    def test_move_arrives_at_finite_speed(self, device: Servos) -> None:
        joint = next(iter(device.joints))
        cfg = device.joints[joint]
        start = device.positions()[joint]
        target = cfg.max_deg if abs(cfg.max_deg - start) > abs(cfg.min_deg - start) else cfg.min_deg
        target = start + (target - start) / 2
        distance = abs(target - start)
        device.move({joint: target}, speed_dps=cfg.max_speed_dps)
        travel = distance / cfg.max_speed_dps
        self.advance(device, travel / 4)
        assert device.is_moving(joint)
        midway = device.positions()[joint]
        assert abs(midway - start) < distance * 0.9, "the joint jumped to its target"
        self.advance(device, travel + 0.5)
        assert not device.is_moving(joint)
        assert device.positions()[joint] == pytest.approx(target, abs=0.5)

    def test_duration_moves_joints_together(self, device: Servos) -> None:
        names = list(device.joints)[:2]
        targets = {n: (device.joints[n].min_deg + device.joints[n].max_deg) / 4 for n in names}
        device.move(targets, duration_s=1.0)
        self.advance(device, 1.3)
        assert not device.is_moving()
        for name in names:
            assert device.positions()[name] == pytest.approx(targets[name], abs=0.5)

    @pytest.mark.parametrize("excess", [1.0, 1000.0, float("inf"), float("nan")])
    def test_target_outside_limits_is_rejected_before_sending(self, device: Servos, excess: float) -> None:
        joint = next(iter(device.joints))
        before = self.sent_count(device)
        with pytest.raises(JointLimitError) as info:
            device.move({joint: device.joints[joint].max_deg + excess})
        assert joint in str(info.value)
        assert not device.is_moving()
        if before is not None:
            assert self.sent_count(device) == before

    def test_speed_above_maximum_is_rejected(self, device: Servos) -> None:
        joint = next(iter(device.joints))
        with pytest.raises(JointLimitError, match="speed"):
            device.move({joint: device.joints[joint].rest_deg}, speed_dps=device.joints[joint].max_speed_dps * 2)

    def test_unknown_joint_is_rejected(self, device: Servos) -> None:
        with pytest.raises(JointLimitError, match="unknown joint"):
            device.move({"tail": 0.0})

    def test_torque_off_and_on(self, device: Servos) -> None:
        device.set_torque(False)
        device.set_torque(True)
        with pytest.raises(JointLimitError):
            device.set_torque(True, ["tail"])


class TabletContract(DeviceContract):
    interface = Tablet

    def choose(self, device: Any, index: int) -> None:
        """Make the user pick option ``index`` of what is on screen."""
        raise NotImplementedError

    def wait_for_events(self, device: Any) -> None:
        self.advance(device, 0.1)

    def any_operation(self, device: Any) -> None:
        device.show_text("hello")

    def test_show_each_kind_of_content(self, device: Tablet) -> None:
        ids = [
            device.show_image("cat.png"),
            device.show_video("intro.mp4"),
            device.show_text("¡Hola!"),
            device.show_menu("Pick a game", ["quiz", "memory"]),
            device.show_question("2 + 2?", ["3", "4", "5"], correct=1),
        ]
        assert ids == sorted(set(ids))
        assert device.content_id == ids[-1]
        device.clear()
        assert device.current is None

    def test_choice_event_names_the_option_and_the_screen(self, device: Tablet) -> None:
        cid = device.show_question("Capital of Spain?", ["Madrid", "Paris"], correct=0)
        device.poll_events()
        self.choose(device, 0)
        self.wait_for_events(device)
        events = device.poll_events()
        assert len(events) == 1
        event = events[0]
        assert (event.kind, event.choice, event.choice_text, event.content_id) == (
            TabletEventKind.CHOICE,
            0,
            "Madrid",
            cid,
        )

    def test_invalid_content_is_rejected(self, device: Tablet) -> None:
        with pytest.raises(InvalidCommandError):
            device.show_menu("empty", [])
        with pytest.raises(InvalidCommandError):
            device.show_question("?", ["a"], correct=3)


class SpeakerContract(DeviceContract):
    interface = Speaker

    def any_operation(self, device: Any) -> None:
        device.say("hola")

    def test_say_is_non_blocking_and_busy(self, device: Speaker) -> None:
        t0 = device.clock.now()
        device.say("¿Alguien quiere jugar conmigo?", language="es")
        assert device.clock.now() - t0 < 0.5
        assert device.is_busy

    def test_stop_ends_speech(self, device: Speaker) -> None:
        device.say("There is someone out there? Do not go and play with me, please, please.")
        device.stop()
        self.advance(device, 0.2)
        assert not device.is_busy

    def test_speech_ends_by_itself(self, device: Speaker) -> None:
        device.say("hi")
        for _ in range(100):
            if not device.is_busy:
                break
            self.advance(device, 0.1)
        assert not device.is_busy

    def test_empty_text_is_rejected(self, device: Speaker) -> None:
        with pytest.raises(InvalidCommandError):
            device.say("   ")
