"""The zenoh driver of the output devices: LEDs, eyes, servos and speaker."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from drivers.zenoh.base import ZenohDevice
from drivers.zenoh.codec import Args, WireError, rgb_to_wire, shape_to_wire
from drivers.zenoh.link import RobotLink
from mini_hw.clock import Clock
from mini_hw.devices import (
    DEFAULT_JOINTS,
    RGB,
    CheekSide,
    Expression,
    Eyes,
    EyeSide,
    JointCommand,
    JointConfig,
    Leds,
    Servos,
    Shape,
    Speaker,
    SpeakerInfo,
)
from mini_hw.errors import DeviceDisconnectedError


class ZenohLeds(ZenohDevice, Leds):
    def _set_heart(self, color: RGB, bpm: float) -> None:
        self._call("set_heart", color=rgb_to_wire(color), bpm=bpm)

    def _set_cheek(self, side: CheekSide, color: RGB) -> None:
        self._call("set_cheek", side=side, color=rgb_to_wire(color))

    def _set_mouth(self, level: int, color: RGB) -> None:
        self._call("set_mouth", level=level, color=rgb_to_wire(color))

    def _set_brightness(self, brightness: float) -> None:
        self._call("set_brightness", brightness=brightness)


class ZenohEyes(ZenohDevice, Eyes):
    def _show(self, eye: EyeSide, expression: Expression) -> None:
        self._call("show", expression=expression.value, eye=eye)

    def _draw(self, eye: EyeSide, shapes: list[Shape]) -> None:
        self._call("draw", eye=eye, shapes=[shape_to_wire(s) for s in shapes])


class ZenohServos(ZenohDevice, Servos):
    """The robot's joints, with the robot's own limits (fetched at open) checked here first."""

    def __init__(self, params: Any = None, *, clock: Clock | None = None, name: str | None = None):
        super().__init__(params, clock=clock, name=name)
        self._joints: dict[str, JointConfig] = dict(DEFAULT_JOINTS)

    @property
    def joints(self) -> Mapping[str, JointConfig]:
        return self._joints

    def _start(self, link: RobotLink) -> None:
        a = Args(self._checked(link.call("describe"), dict), self.name)
        table = a.table("joints")
        joints = {}
        try:
            for name in table.data:
                j = table.table(name)
                joints[name] = JointConfig(
                    j.number("min_deg"), j.number("max_deg"), j.number("max_speed_dps"), j.number("rest_deg")
                )
        except (WireError, ValueError) as exc:
            raise DeviceDisconnectedError(self.name, f"robot joint limits: {exc}") from None
        self._joints = joints

    def _move(self, plan: dict[str, JointCommand]) -> None:
        wire = {j: {"target_deg": c.target_deg, "speed_dps": c.speed_dps} for j, c in plan.items()}
        self._call("move_plan", plan=wire)

    def _positions(self) -> dict[str, float]:
        positions = self._checked(self._call("positions"), dict)
        a = Args(positions, self.name)
        return {joint: a.number(joint) for joint in positions}

    def _set_torque(self, enabled: bool, joints: list[str]) -> None:
        self._call("set_torque", enabled=enabled, joints=joints)

    def _is_moving(self, joint: str | None) -> bool:
        return bool(self._checked(self._call("is_moving", joint=joint), bool))


class ZenohSpeaker(ZenohDevice, Speaker):
    """The robot's speaker; the robot's own LEDs follow its speech (the client's are not used)."""

    def __init__(self, params: Any = None, *, clock: Clock | None = None, name: str | None = None):
        super().__init__(params, clock=clock, name=name)
        self._info = SpeakerInfo()

    @property
    def info(self) -> SpeakerInfo:
        """The robot speaker's languages and sounds, fetched at open (the defaults before)."""
        return self._info

    def _start(self, link: RobotLink) -> None:
        a = Args(self._checked(link.call("describe"), dict), self.name)
        try:
            self._info = SpeakerInfo(
                languages=tuple(a.texts("languages")), default_language=a.text("default_language"),
                sounds=tuple(a.texts("sounds")), max_text_chars=a.integer("max_text_chars"),
            )
        except (WireError, ValueError) as exc:
            raise DeviceDisconnectedError(self.name, f"robot speaker description: {exc}") from None

    def _say(self, text: str, language: str | None) -> None:
        self._call("say", text=text, language=language)

    def _play(self, sound: str) -> None:
        self._call("play", sound=sound)

    def _is_busy(self) -> bool:
        return bool(self._checked(self._call("is_busy"), bool))

    def _stop(self) -> None:
        self._call("stop")
