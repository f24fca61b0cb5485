"""The telemetry bus: nothing happens while nobody listens, listeners get what the devices and the
loop did, and a broken listener never breaks the robot."""

from __future__ import annotations

from typing import Any

import pytest

import dms.telemetry.topics  # noqa: F401  (declares the DMS topics)
from hal_fakes.robot import fake_robot
from mini_hw import telemetry
from mini_hw.clock import SimulatedClock
from mini_hw.devices import RGB

JSON_TOPICS = {
    "/servos/state", "/eyes/expression", "/leds/state", "/tablet/screen", "/tablet/event", "/speaker/utterance",
    "/touch/event", "/voice/segment", "/dms/state", "/dms/q_update",
}  # fmt: skip
BUS_TOPICS = JSON_TOPICS | {"/camera/frame", "/perception/detections"}
FOXGLOVE_CHANNELS = JSON_TOPICS | {"/camera/color", "/camera/depth", "/camera/confidence", "/perception/detections",
                                   "/perception/identity"}  # fmt: skip
"""What Foxglove sees: each frame of /camera/frame becomes three image channels."""


def test_every_channel_of_the_issue_is_a_topic() -> None:
    assert {t.name for t in telemetry.topics()} >= BUS_TOPICS


def test_no_subscriber_means_not_subscribed() -> None:
    assert not any(t.subscribed for t in telemetry.topics())


def test_devices_publish_their_commands_and_events() -> None:
    clock = SimulatedClock(5.0)
    got: list[tuple[str, float, Any]] = []
    with fake_robot(clock) as robot, telemetry.subscribe(lambda t, ts, m: got.append((t.name, ts, m))):
        robot.servos.move({"head_pan": 30.0})
        robot.servos.positions()
        robot.eyes.show("happy")
        robot.leds.set_heart(RGB(255, 0, 0))
        robot.speaker.say("hola", "es")
        robot.tablet.show_text("hi")
        robot.touch.touch("head")
        robot.touch.poll_events()
    by_topic = {name: m for name, _, m in reversed(got)}
    assert by_topic["/servos/state"]["goal_deg"] == {"head_pan": 30.0}
    assert any("position_deg" in m for name, _, m in got if name == "/servos/state")
    assert by_topic["/eyes/expression"]["expression"] == "happy"
    assert by_topic["/leds/state"]["heart"] == {"r": 255, "g": 0, "b": 0}
    assert {"say": "hola", "language": "es"} in [m for name, _, m in got if name == "/speaker/utterance"]
    assert by_topic["/tablet/screen"]["text"] == "hi"
    assert by_topic["/touch/event"] == {"pad": "head", "touched": True, "timestamp": 5.0}
    assert all(ts == 5.0 for _, ts, _ in got)
    assert not telemetry.SERVOS.subscribed


def test_a_failing_subscriber_is_counted_not_raised() -> None:
    def broken(topic: telemetry.Topic, t: float, message: Any) -> None:
        raise RuntimeError("boom")

    errors_before = telemetry.EYES.errors
    with fake_robot(SimulatedClock()) as robot, telemetry.subscribe(broken, ["/eyes/expression"]):
        robot.eyes.show("happy")
        robot.eyes.show("sad")
    assert telemetry.EYES.errors == errors_before + 4  # two eyes, two expressions


def test_unknown_topic_and_kind_are_refused() -> None:
    with pytest.raises(ValueError, match="no telemetry topic"):
        telemetry.subscribe(lambda *a: None, ["/nope"])
    with pytest.raises(ValueError, match="not 'image'"):
        telemetry.topic("/dms/state", "image")
