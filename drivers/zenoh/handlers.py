"""What each ``mini/<robot>/<device>/call/<method>`` queryable does on the served robot.

Every handler takes the robot's device and the request's checked fields (:class:`Args`) and calls
the device's *public* method, so the interface validates the values exactly as it does for a local
caller; the handlers only check that the fields have the right JSON types. A handler returns a
JSON-able result.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

from drivers.zenoh.codec import Args, WireError, content_from_wire, rgb_to_wire, shape_from_wire
from mini_hw.device import Device
from mini_hw.devices import Camera, Eyes, Leds, Servos, Speaker, Tablet, TouchSensors, VoiceActivity

Handler = Callable[[Any, Args], Any]


def _camera_describe(camera: Camera, a: Args) -> Any:
    return dataclasses.asdict(camera.info)


def _touch_describe(touch: TouchSensors, a: Args) -> Any:
    return {"pads": list(touch.pads)}


def _leds_state(leds: Leds, a: Args) -> Any:
    s = leds.state()
    return {
        "heart": rgb_to_wire(s.heart), "heart_bpm": s.heart_bpm, "left_cheek": rgb_to_wire(s.left_cheek),
        "right_cheek": rgb_to_wire(s.right_cheek), "mouth_level": s.mouth_level,
        "mouth_color": rgb_to_wire(s.mouth_color), "brightness": s.brightness,
    }


def _eyes_draw(eyes: Eyes, a: Args) -> None:
    shapes = [shape_from_wire(item, a.device, f"shapes[{i}]") for i, item in enumerate(a.array("shapes"))]
    eyes.draw(a.text("eye"), shapes)


def _floats(a: Args, key: str) -> dict[str, float]:
    table = a.table(key)
    return {name: table.number(name) for name in table.data}


def _servos_describe(servos: Servos, a: Args) -> Any:
    return {"joints": {name: dataclasses.asdict(cfg) for name, cfg in servos.joints.items()}}


def _servos_move(servos: Servos, a: Args) -> None:
    servos.move(
        _floats(a, "targets"), speed_dps=a.number("speed_dps", optional=True),
        duration_s=a.number("duration_s", optional=True),
    )


def _servos_move_plan(servos: Servos, a: Args) -> None:
    """Per-joint targets and speeds (what a client's interface already planned), checked again here.

    Joints sharing a speed move in one call; a speed the client computed for a timed move may
    exceed the maximum by the planner's rounding tolerance, so it is capped at the maximum.
    """
    plan = a.table("plan")
    groups: dict[float, dict[str, float]] = {}
    for joint in plan.data:
        cmd = plan.table(joint)
        speed = cmd.number("speed_dps")
        cfg = servos.joints.get(joint)
        if cfg is not None and cfg.max_speed_dps < speed <= cfg.max_speed_dps * (1 + 1e-9):
            speed = cfg.max_speed_dps
        groups.setdefault(speed, {})[joint] = cmd.number("target_deg")
    if not groups:
        raise WireError(a.device, "field 'plan': no joint targets given")
    for speed, targets in groups.items():
        servos.move(targets, speed_dps=speed)


def _servos_torque(servos: Servos, a: Args) -> None:
    servos.set_torque(a.flag("enabled"), a.texts("joints", optional=True))


def _speaker_describe(speaker: Speaker, a: Args) -> Any:
    return dataclasses.asdict(speaker.info)


def _tablet_describe(tablet: Tablet, a: Args) -> Any:
    info = tablet.info
    return {"media_types": {k: list(v) for k, v in info.media_types.items()}, "max_options": info.max_options,
            "max_text_chars": info.max_text_chars}


def _tablet_show(tablet: Tablet, a: Args) -> int:
    return tablet.show(content_from_wire(a.table("content")))


COMMANDS: dict[type[Device], dict[str, Handler]] = {
    Camera: {"describe": _camera_describe},
    TouchSensors: {"describe": _touch_describe, "state": lambda d, a: d.state()},
    VoiceActivity: {"is_speech": lambda d, a: d.is_speech},
    Leds: {
        "set_heart": lambda d, a: d.set_heart(a.rgb("color"), a.number("bpm", optional=True)),
        "set_cheek": lambda d, a: d.set_cheek(a.text("side"), a.rgb("color")),
        "set_mouth": lambda d, a: d.set_mouth(a.integer("level"), a.rgb("color", optional=True)),
        "set_brightness": lambda d, a: d.set_brightness(a.number("brightness")),
        "state": _leds_state,
    },
    Eyes: {
        "show": lambda d, a: d.show(a.text("expression"), a.text("eye", optional=True)),
        "draw": _eyes_draw,
        "expressions": lambda d, a: {side: d.expression(side) for side in ("left", "right")},
    },
    Servos: {
        "describe": _servos_describe,
        "move": _servos_move,
        "move_plan": _servos_move_plan,
        "positions": lambda d, a: d.positions(),
        "set_torque": _servos_torque,
        "is_moving": lambda d, a: d.is_moving(a.text("joint", optional=True)),
    },
    Tablet: {"describe": _tablet_describe, "show": _tablet_show, "clear": lambda d, a: d.clear()},
    Speaker: {
        "describe": _speaker_describe,
        "say": lambda d, a: d.say(a.text("text"), a.text("language", optional=True)),
        "play": lambda d, a: d.play(a.text("sound")),
        "is_busy": lambda d, a: d.is_busy,
        "stop": lambda d, a: d.stop(),
    },
}


def commands_for(device: Device) -> dict[str, Handler]:
    """The command table of ``device``'s interface."""
    for interface, table in COMMANDS.items():
        if isinstance(device, interface):
            return table
    return {}
