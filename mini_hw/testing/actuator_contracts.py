"""Contract tests of the output devices: LEDs, eyes, servos."""

from __future__ import annotations

import threading
from typing import Any

import pytest

from mini_hw.devices import (
    EYE_SIDES,
    JOINT_NAMES,
    RGB,
    Circle,
    Clear,
    Expression,
    Eyes,
    Leds,
    Line,
    Rectangle,
    Servos,
    Shape,
)
from mini_hw.errors import InvalidCommandError, JointLimitError
from mini_hw.testing.device_contract import DeviceContract
from mini_hw.testing.inputs import (
    EYES_BAD_INPUTS,
    EYES_EDGE_INPUTS,
    LEDS_BAD_INPUTS,
    LEDS_EDGE_INPUTS,
    SERVOS_BAD_INPUTS,
    SERVOS_EDGE_INPUTS,
)


class LedsContract(DeviceContract):
    interface = Leds
    bad_inputs = LEDS_BAD_INPUTS
    edge_inputs = LEDS_EDGE_INPUTS

    def snapshot(self, device: Any) -> object:
        return device.state()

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

    def test_state_holds_plain_python_values(self, device: Any) -> None:
        import numpy as np

        device.set_heart(RGB(np.uint8(9), 8, 7), np.float32(60))  # type: ignore[arg-type]
        device.set_mouth(np.int64(4))
        device.set_brightness(np.float64(0.5))
        state = device.state()
        assert type(state.heart.r) is int and type(state.heart_bpm) is float
        assert type(state.mouth_level) is int and type(state.brightness) is float

    def test_concurrent_writers_lose_nothing(self, device: Leds) -> None:
        """The speaker's mouth worker and the behaviours write at once: the interface's lock
        keeps every update (each thread owns one field, so the final state is known)."""
        colours = [RGB(i, 255 - i, 7) for i in range(0, 250, 25)]
        writers = [
            lambda i: device.set_mouth(i % 9),
            lambda i: device.set_heart(colours[i % len(colours)], 60 + i % 10),
            lambda i: device.set_cheek("left", colours[i % len(colours)]),
            lambda i: device.set_brightness((i % 10) / 10),
        ]
        rounds = 40
        errors: list[BaseException] = []

        def run(write: Any) -> None:
            try:
                for i in range(rounds):
                    write(i)
            except BaseException as exc:  # noqa: BLE001 - reported by the test thread
                errors.append(exc)

        threads = [threading.Thread(target=run, args=(w,)) for w in writers]
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout=60)
        assert not any(t.is_alive() for t in threads) and not errors, errors
        last = rounds - 1
        state = device.state()
        assert state.mouth_level == last % 9
        assert (state.heart, state.heart_bpm) == (colours[last % len(colours)], 60 + last % 10)
        assert state.left_cheek == colours[last % len(colours)]
        assert state.brightness == (last % 10) / 10

    def test_all_off(self, device: Leds) -> None:
        device.set_mouth(8)
        device.all_off()
        assert device.state().mouth_level == 0 and device.state().heart == RGB(0, 0, 0)


class EyesContract(DeviceContract):
    interface = Eyes
    bad_inputs = EYES_BAD_INPUTS
    edge_inputs = EYES_EDGE_INPUTS

    def snapshot(self, device: Any) -> object:
        return tuple(device.expression(side) for side in EYE_SIDES)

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
        with pytest.raises(InvalidCommandError, match=r"Circle.x must be in \[0, 127\]"):
            device.draw("left", [Circle(200, 64, 5, RGB(1, 1, 1))])


class ServosContract(DeviceContract):
    interface = Servos
    bad_inputs = SERVOS_BAD_INPUTS
    edge_inputs = SERVOS_EDGE_INPUTS

    def snapshot(self, device: Any) -> object:
        return device.is_moving()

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
