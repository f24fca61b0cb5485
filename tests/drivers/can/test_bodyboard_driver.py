"""The touch and LED drivers against the emulated board on python-can's virtual bus."""

from __future__ import annotations

import socket
import threading
import time
from dataclasses import replace

import can
import pytest

from drivers.bodyboard import protocol as p
from drivers.bodyboard.leds import CanLeds
from drivers.bodyboard.link import BodyBoardLink
from drivers.bodyboard.params import BodyBoardParams
from drivers.bodyboard.touch import CanTouchParams, CanTouchSensors
from drivers.bodyboard.transport import open_bus
from hal_fakes.emulators.bodyboard import BodyBoardEmulator
from hal_fakes.emulators.socketcand import SocketcandHub
from mini_hw.clock import SimulatedClock
from mini_hw.config import parse_config
from mini_hw.devices.leds import RGB
from mini_hw.errors import (
    ConfigError,
    DeviceDisconnectedError,
    DeviceInitError,
    DeviceOperationError,
    DeviceTimeoutError,
    InvalidCommandError,
)
from mini_hw.events import FaultEvent
from mini_hw.robot import Robot
from tests.drivers.can.conftest import WAIT_S, board_link, settle, wait_until

# -- LEDs ------------------------------------------------------------------------------------


def test_led_commands_reach_the_board_and_are_acknowledged(leds: CanLeds, emulator: BodyBoardEmulator) -> None:
    leds.set_heart(RGB(255, 0, 40), 72.5)
    leds.set_cheek("left", RGB(1, 2, 3))
    leds.set_cheek("right", RGB(4, 5, 6))
    leds.set_mouth(6, RGB(0, 255, 0))
    leds.set_brightness(0.5)
    board = emulator.leds
    assert (board.heart, board.heart_bpm) == (RGB(255, 0, 40), 72.5)
    assert (board.left_cheek, board.right_cheek) == (RGB(1, 2, 3), RGB(4, 5, 6))
    assert (board.mouth_level, board.mouth_color) == (6, RGB(0, 255, 0))
    assert board.brightness == pytest.approx(0.5, abs=0.004)
    assert emulator.stats.acks == 5
    assert [c.frame_id for c in emulator.commands] == [
        p.LED_HEART,
        p.LED_CHEEK,
        p.LED_CHEEK,
        p.LED_MOUTH,
        p.LED_BRIGHTNESS,
    ]


def test_invalid_command_sends_nothing(leds: CanLeds, emulator: BodyBoardEmulator) -> None:
    with pytest.raises(InvalidCommandError):
        leds.set_mouth(9)
    assert emulator.commands == []


def test_missing_ack_times_out_with_the_command_named(leds: CanLeds, emulator: BodyBoardEmulator) -> None:
    emulator.ack_enabled = False
    with pytest.raises(DeviceTimeoutError, match="did not acknowledge LED_MOUTH") as info:
        leds.set_mouth(3)
    assert isinstance(info.value, TimeoutError) and "leds" in str(info.value)
    assert leds.state().mouth_level == 0, "a failed command must not change the recorded state"
    emulator.ack_enabled = True
    leds.set_mouth(3)
    assert leds.state().mouth_level == 3


def test_rejected_command_raises(leds: CanLeds, emulator: BodyBoardEmulator) -> None:
    link = leds.link
    assert link is not None

    def out_of_range(seq: int) -> can.Message:  # bypasses the HAL's validation: what the board must refuse
        return can.Message(arbitration_id=p.LED_MOUTH, data=bytes([9, 0, 0, 0, seq]), is_extended_id=False)

    with pytest.raises(DeviceOperationError, match="rejected the command: out_of_range"):
        link.command(out_of_range, "leds")
    assert emulator.stats.rejected == 1


def test_fire_and_forget_when_ack_timeout_is_zero(
    channel: str, clock: SimulatedClock, emulator: BodyBoardEmulator
) -> None:
    with board_link(channel, clock, ack_timeout_s=0.0) as link, CanLeds(resource=link) as dev:
        emulator.ack_enabled = False
        dev.set_mouth(4)
        wait_until(lambda: emulator.leds.mouth_level == 4, what="the board to apply the command")


# -- touch -----------------------------------------------------------------------------------


def test_touch_and_release_events_carry_the_board_time(
    touch: CanTouchSensors, emulator: BodyBoardEmulator, clock: SimulatedClock
) -> None:
    clock.advance(1.0)
    emulator.touch(1)  # belly, at board time 1.000 s
    clock.advance(0.05)
    emulator.heartbeat_now()
    settle(touch.link, emulator)
    assert touch.state()["belly"] is True
    clock.advance(0.2)
    emulator.release(1)
    clock.advance(0.05)
    settle(touch.link, emulator)
    events = touch.poll_events()
    assert [(e.pad, e.touched) for e in events] == [("belly", True), ("belly", False)]
    assert events[0].timestamp == pytest.approx(1.0, abs=0.0011)
    assert events[1].timestamp == pytest.approx(1.25, abs=0.0011)


def test_a_glitch_on_the_pad_gives_no_event(
    touch: CanTouchSensors, emulator: BodyBoardEmulator, clock: SimulatedClock
) -> None:
    emulator.touch(0)
    clock.advance(0.01)
    emulator.release(0)
    settle(touch.link, emulator)
    clock.advance(0.5)
    emulator.heartbeat_now()
    settle(touch.link, emulator)
    assert touch.poll_events() == []
    assert touch.state()["head"] is False


def test_pads_touched_at_open_are_the_initial_state_not_events(
    link: BodyBoardLink, emulator: BodyBoardEmulator
) -> None:
    settle(link, emulator)  # the status the board sent at its start (pads free) is read before they change
    emulator.set_pads(0b0100)
    with CanTouchSensors(resource=link) as dev:
        assert dev.state()["left_arm"] is True
        assert dev.poll_events() == []


def test_too_many_pads_is_a_config_error() -> None:
    with pytest.raises(ValueError, match="at most 8 pads"):
        CanTouchParams(pads=tuple(f"p{i}" for i in range(9)))


# -- heartbeat and faults --------------------------------------------------------------------


def test_missing_heartbeat_marks_both_unhealthy_and_recovery_is_automatic(
    touch: CanTouchSensors, leds: CanLeds, emulator: BodyBoardEmulator, clock: SimulatedClock
) -> None:
    assert touch.health().ok and leds.health().ok
    emulator.pause_heartbeat()
    clock.advance(0.4)
    assert touch.health().ok, "400 ms without a heartbeat is still within the limit"
    clock.advance(0.2)
    health = touch.health()
    assert not health.ok and "no heartbeat" in health.detail
    assert not leds.health().ok
    faults = touch.poll_faults()
    assert len(faults) == 1 and isinstance(faults[0].error, DeviceTimeoutError) and not faults[0].recovered
    assert "touch" in str(faults[0].error)
    assert [f.recovered for f in leds.poll_faults()] == [False]
    with pytest.raises(DeviceTimeoutError, match="not answering"):
        leds.set_mouth(2)  # fails at once: no ack wait on a silent board
    assert emulator.commands == []
    emulator.resume_heartbeat()
    wait_until(lambda: touch.health().ok, what="recovery after the heartbeat returned")
    assert leds.health().ok
    assert [f.recovered for f in touch.poll_faults()] == [True]
    assert [f.recovered for f in leds.poll_faults()] == [True]
    leds.set_mouth(2)
    assert emulator.leds.mouth_level == 2


def test_unknown_and_malformed_frames_are_counted_and_ignored(
    touch: CanTouchSensors, leds: CanLeds, emulator: BodyBoardEmulator
) -> None:
    emulator.send_raw(can.Message(arbitration_id=0x7AB, data=b"\x01\x02", is_extended_id=False))
    emulator.send_raw(can.Message(arbitration_id=0x1ABCDEF, data=b"", is_extended_id=True))
    emulator.send_raw(can.Message(arbitration_id=p.HEARTBEAT, data=b"\x00", is_extended_id=False))
    emulator.send_raw(can.Message(arbitration_id=p.TOUCH_STATUS, data=b"\x01\x02\x03", is_extended_id=False))
    emulator.send_raw(can.Message(is_error_frame=True))
    settle(touch.link, emulator)
    stats = touch.stats
    assert (stats.unknown_frames, stats.malformed_frames, stats.error_frames) == (2, 2, 1)
    assert "TOUCH_STATUS" in stats.last_malformed
    assert touch.health().ok and touch.poll_faults() == []
    leds.set_mouth(2)
    assert not any(touch.state().values())


def test_board_error_frames_become_faults_of_the_devices_they_concern(
    touch: CanTouchSensors, leds: CanLeds, emulator: BodyBoardEmulator
) -> None:
    emulator.raise_error(p.BoardErrorCode.LED_OVERCURRENT, detail=3)
    settle(touch.link, emulator)
    assert touch.poll_faults() == []
    faults = leds.poll_faults()
    assert len(faults) == 1 and "led_overcurrent" in str(faults[0].error)
    emulator.raise_error(p.BoardErrorCode.BROWNOUT)
    settle(touch.link, emulator)
    assert len(touch.poll_faults()) == 1 and len(leds.poll_faults()) == 1


def test_board_fault_state_in_the_heartbeat_is_unhealthy(touch: CanTouchSensors, emulator: BodyBoardEmulator) -> None:
    emulator.board_state = p.BoardState.FAULT
    emulator.heartbeat_now()
    settle(touch.link, emulator)
    assert not touch.health().ok and "fault" in touch.poll_faults()[0].error.__str__()
    emulator.board_state = p.BoardState.OK
    emulator.heartbeat_now()
    settle(touch.link, emulator)
    assert touch.health().ok


def test_led_state_is_restored_after_the_board_reboots(
    leds: CanLeds, emulator: BodyBoardEmulator, clock: SimulatedClock
) -> None:
    leds.set_heart(RGB(200, 0, 0), 60)
    leds.set_cheeks(RGB(0, 0, 90))
    leds.set_mouth(5, RGB(0, 255, 0))
    leds.set_brightness(0.6)
    clock.advance(3.0)
    emulator.heartbeat_now()
    emulator.restart()
    wait_until(lambda: leds.restores == 1, what="the restore after the reboot")
    # The restore is sent without waiting for acknowledgements (from the reader thread): wait for
    # the board to have processed its last frame, the mouth (a board processes frames in order),
    # then for the driver to have read the acknowledgements the board sent back. `settle` alone
    # waits only for the second (CI once found the board still dark).
    wait_until(lambda: emulator.leds.mouth_level == 5, what="the board to process the restore")
    settle(leds.link, emulator)
    board = emulator.leds
    assert (board.heart, board.heart_bpm, board.left_cheek, board.right_cheek) == (
        RGB(200, 0, 0),
        60.0,
        RGB(0, 0, 90),
        RGB(0, 0, 90),
    )
    assert (board.mouth_level, board.mouth_color) == (5, RGB(0, 255, 0))
    assert board.brightness == pytest.approx(0.6, abs=0.004)
    assert leds.stats.board_restarts == 1 and leds.stats.unmatched_acks == 0
    leds.set_mouth(1)  # acknowledged commands still work after the restore


def test_a_reboot_right_after_the_previous_boot_is_seen_by_its_boot_count(
    leds: CanLeds, touch: CanTouchSensors, emulator: BodyBoardEmulator
) -> None:
    """The board reboots before its uptime passes the last heartbeat's: only the count tells."""
    leds.set_heart(RGB(255, 0, 0), 70)
    leds.poll_faults()
    emulator.restart()  # the simulated clock did not move: uptime 0 again, as in the last heartbeat
    wait_until(lambda: leds.restores == 1, what="the restore after the reboot")
    wait_until(lambda: emulator.leds.heart == RGB(255, 0, 0), what="the board to process the restore")
    settle(leds.link, emulator)
    assert (emulator.leds.heart, emulator.leds.heart_bpm) == (RGB(255, 0, 0), 70.0), "the heart is lit again"
    for device in (leds, touch):
        faults = device.poll_faults()
        assert [f.recovered for f in faults] == [False, True], "reported once, then recovered"
        assert "rebooted" in str(faults[0].error) and device.name in str(faults[0].error)
    assert leds.stats.board_restarts == 1 and leds.health().ok


def test_firmware_without_a_boot_count_is_still_seen_rebooting_by_its_uptime(
    leds: CanLeds, emulator: BodyBoardEmulator, clock: SimulatedClock
) -> None:
    emulator.count_boots = False
    leds.set_mouth(7)
    clock.advance(2.0)
    settle(leds.link, emulator)
    emulator.restart()
    wait_until(lambda: leds.restores == 1, what="the restore after the reboot")
    wait_until(lambda: emulator.leds.mouth_level == 7, what="the board to process the restore")
    settle(leds.link, emulator)
    assert emulator.leds.mouth_level == 7


def test_touch_timestamps_follow_the_board_clock_after_a_reboot(
    touch: CanTouchSensors, emulator: BodyBoardEmulator, clock: SimulatedClock
) -> None:
    clock.advance(5.0)
    settle(touch.link, emulator)
    emulator.restart()  # board time starts again at 0 while the robot clock is at 5 s
    settle(touch.link, emulator)  # (on a simulated clock, time must not jump while frames are in flight)
    clock.advance(0.5)
    emulator.touch(2)
    clock.advance(0.1)
    settle(touch.link, emulator)
    events = touch.poll_events()
    assert [(e.pad, e.touched) for e in events] == [("left_arm", True)]
    assert events[0].timestamp == pytest.approx(5.5, abs=0.0011)


def test_a_dead_bus_is_reported_fails_commands_fast_and_is_reopened(
    touch: CanTouchSensors, leds: CanLeds, emulator: BodyBoardEmulator
) -> None:
    link = touch.link
    assert link is not None and link.bus is not None
    leds.set_heart(RGB(0, 0, 200))
    link.bus.shutdown()  # the adapter goes away under the reader thread
    wait_until(lambda: link.stats.bus_losses == 1, what="the reader to see the bus gone")
    faults = leds.poll_faults()
    assert faults and isinstance(faults[0].error, DeviceDisconnectedError), faults
    assert "CAN receive failed" in str(faults[0].error)
    assert not link.failed, "a lost bus is not a dead reader thread"
    # The link reopens the bus at once (a virtual channel is always there): the board answers on
    # the new bus, the LEDs' state is sent again and both devices are reported recovered. The
    # recovery may come before the poll above (a loaded machine runs the reader first): keep them all.

    def recovered(device: CanLeds | CanTouchSensors, seen: list[FaultEvent]) -> bool:
        seen.extend(device.poll_faults())
        return any(f.recovered for f in seen)

    touch_faults: list[FaultEvent] = []
    wait_until(lambda: recovered(touch, touch_faults), what="touch to be recovered")
    wait_until(lambda: recovered(leds, faults), what="the LEDs to be recovered")
    assert link.stats.reconnects == 1 and leds.restores == 1
    wait_until(lambda: emulator.leds.heart == RGB(0, 0, 200), what="the board to process the restore")
    settle(link, emulator)
    leds.set_mouth(3)
    assert emulator.leds.mouth_level == 3


def _on_a_socketcand_server(**timing: float) -> tuple[SocketcandHub, BodyBoardEmulator, BodyBoardLink]:
    """A socketcand server, the board on it and a link open to it (``timing``: the link's params)."""
    hub = SocketcandHub().start()
    host, port = hub.address
    board = BodyBoardEmulator("can0", interface="socketcand", bus_options={"host": host, "port": port}).start()
    params = replace(BodyBoardParams(interface="socketcand", channel="can0", host=host, port=port,
                                     open_timeout_s=WAIT_S), **timing)  # fmt: skip
    link = BodyBoardLink(params, name="body")
    link.open()
    return hub, board, link


@pytest.mark.filterwarnings("ignore::pytest.PytestUnhandledThreadExceptionWarning")  # the board's BrokenPipe
def test_a_socketcand_server_gone_and_back(channel: str) -> None:
    """python-can's socketcand client reads a closed connection as a quiet bus and raises the
    socket's BrokenPipeError on send: the link reports the loss once, fails LED commands fast with a
    HAL error naming the bus, and is back on the server's return, the LED state restored."""
    hub, board, link = _on_a_socketcand_server(ack_timeout_s=WAIT_S, heartbeat_timeout_s=0.3, reconnect_interval_s=0.05)
    host, port = hub.address
    leds = CanLeds(resource=link, name="leds")
    leds.open()
    try:
        leds.set_heart(RGB(10, 20, 30))
        hub.stop()
        wait_until(lambda: link.lost is not None and link.bus is None, what="the bus to be lost")
        for _ in range(3):  # every command: a HAL error at once, never a socket error
            with pytest.raises(DeviceDisconnectedError, match="is lost"):
                leds.set_mouth(2)
        faults = leds.poll_faults()
        assert len([f for f in faults if not f.recovered]) == 1, faults
        assert "reopening" in leds.health().detail
        hub = SocketcandHub(host, port).start()
        board.stop()
        board.start(rejoin=True)  # the board stayed powered: it joins the new server
        wait_until(lambda: any(f.recovered for f in leds.poll_faults()), what="the LEDs back")
        wait_until(lambda: board.leds.heart == RGB(10, 20, 30), what="the board to process the restore")
        assert leds.restores == 1
        leds.set_mouth(2)
        assert board.leds.mouth_level == 2
    finally:
        leds.close()
        link.close()
        board.stop()
        hub.stop()


@pytest.mark.filterwarnings("ignore::pytest.PytestUnhandledThreadExceptionWarning")  # the board's BrokenPipe
def test_a_closed_socketcand_connection_is_seen_at_once_not_at_the_heartbeat_timeout(channel: str) -> None:
    """python-can's socketcand client reads a closed connection as a quiet bus, and busily: its
    ``recv`` polls the readable, empty socket until its timeout, so the link's reader spun at a
    whole core (starving the decision loop's thread in the same process) until the heartbeat
    timeout said the board was silent. The link sees the close itself: the bus is lost at once
    (here the heartbeat timeout is 30 s, and nothing is sent that could fail). A close with unread
    bytes is a reset, which python-can's ``recv`` raises: lost at once as well."""
    hub, board, link = _on_a_socketcand_server(heartbeat_timeout_s=30.0, reconnect_interval_s=0.05)
    touch = CanTouchSensors(resource=link, name="touch")
    touch.open()
    try:
        hub.stop()
        wait_until(lambda: link.lost is not None, timeout=10.0, what="the closed connection to be seen")
        # The server's close reaches the client as end of file (its FIN) or, when the server
        # went with bytes unread, as a reset (its RST): either is the connection, never the heartbeat.
        message = link.lost.message  # type: ignore[union-attr]
        assert "closed the connection" in message or "Connection reset by peer" in message, message
        assert "heartbeat" not in message, message
        faults = [f for f in touch.poll_faults() if not f.recovered]
        assert len(faults) == 1 and isinstance(faults[0].error, DeviceDisconnectedError), faults
    finally:
        touch.close()
        link.close()
        board.stop()
        hub.stop()


# -- opening and sharing ---------------------------------------------------------------------


def test_open_without_a_board_says_so(channel: str) -> None:
    link = BodyBoardLink(BodyBoardParams(interface="virtual", channel=channel, open_timeout_s=0.2), name="body")
    with pytest.raises(DeviceInitError, match="no heartbeat from the body board on virtual:") as info:
        link.open()
    assert "body" in str(info.value) and not link.is_open


def test_unknown_interface_is_an_init_error(channel: str) -> None:
    link = BodyBoardLink(BodyBoardParams(interface="no-such-interface", channel=channel))
    with pytest.raises(DeviceInitError, match="cannot open CAN interface 'no-such-interface'"):
        link.open()


def test_a_device_on_a_closed_link_says_what_to_open(channel: str, clock: SimulatedClock) -> None:
    dev = CanTouchSensors(resource=board_link(channel, clock))
    with pytest.raises(DeviceInitError, match="link 'bodyboard' on virtual:.* is not open: open it before"):
        dev.open()
    assert not dev.is_open


def test_both_devices_share_one_link_that_outlives_them(
    link: BodyBoardLink, touch: CanTouchSensors, leds: CanLeds, emulator: BodyBoardEmulator
) -> None:
    assert touch.link is leds.link is link and link.attached == ("touch", "leds")
    touch.close()
    assert link.attached == ("leds",) and link.is_open
    leds.set_heart(RGB(9, 9, 9))
    assert emulator.leds.heart == RGB(9, 9, 9)
    leds.close()
    assert link.is_open, "the link belongs to its owner, not to its last device"
    leds.open()
    leds.set_heart(RGB(1, 1, 1))
    assert emulator.leds.heart == RGB(1, 1, 1)


def test_devices_sharing_a_board_share_its_clock(link: BodyBoardLink) -> None:
    stranger = CanTouchSensors(resource=link, clock=SimulatedClock())
    with pytest.raises(DeviceInitError, match="share its clock"):
        stranger.open()
    assert link.attached == ()


def _body_config(channel: str) -> dict[str, object]:
    return {
        "resources": {"body": {"type": "bodyboard", "interface": "virtual", "channel": channel}},
        "touch": {"driver": "bodyboard", "resource": "body", "pads": ["head", "belly"], "debounce_s": 0.02},
        "leds": {"driver": "bodyboard", "resource": "body"},
    }


def test_robot_from_config_opens_the_board_before_its_devices_and_closes_it_after(
    channel: str, clock: SimulatedClock, emulator: BodyBoardEmulator
) -> None:
    robot = Robot.from_config(parse_config(_body_config(channel)), clock=clock)
    assert isinstance(robot.touch, CanTouchSensors) and isinstance(robot.leds, CanLeds)
    board = robot.resources["body"]
    assert isinstance(board, BodyBoardLink) and robot.touch.resource is board is robot.leds.resource
    with robot:
        assert board.attached == ("touch", "leds")
        robot.leds.set_cheeks(RGB(200, 0, 0))
        assert emulator.leds.left_cheek == RGB(200, 0, 0) == emulator.leds.right_cheek
        assert robot.touch.pads == ("head", "belly")
        assert robot.health()["touch"].ok
    assert not board.is_open and board.attached == ()


def test_an_unused_resource_is_not_built(channel: str) -> None:
    cfg = _body_config(channel)
    del cfg["touch"], cfg["leds"]
    robot = Robot.from_config(parse_config(cfg), clock=SimulatedClock())
    assert robot.resources == {}
    with robot:  # no board on the bus, and nothing needs one
        pass


def test_a_failing_board_fails_the_robot_open_naming_it(channel: str) -> None:
    cfg = _body_config(channel)
    cfg["resources"]["body"]["open_timeout_s"] = 0.1  # type: ignore[index]
    robot = Robot.from_config(parse_config(cfg, source="robot.toml"), clock=SimulatedClock())
    with pytest.raises(DeviceInitError, match="body: no heartbeat from the body board"):
        robot.open()
    assert not robot.is_open and not robot.touch.is_open


@pytest.mark.parametrize(
    ("tables", "message"),
    [
        (  # a config written before resources existed: one line saying what to write instead
            {"touch": {"driver": "bodyboard", "interface": "socketcan", "channel": "can0"}},
            "robot.toml [touch] key 'resource': driver 'bodyboard' shares its BodyBoardLink with other devices: "
            "declare [resources.bodyboard] with type = 'bodyboard' (the shared settings go there) and write "
            "resource = 'bodyboard' here",
        ),
        (
            {"resources": {"b": {"type": "bodyboard"}}, "leds": {"driver": "bodyboard"}},
            "[leds] key 'resource': driver 'bodyboard' shares its BodyBoardLink with other devices: write "
            "resource = 'b' here",
        ),
        ({"leds": {"driver": "bodyboard", "resource": "nope"}}, "[leds] key 'resource': no [resources.nope] table"),
        ({"leds": {"driver": "fake", "resource": "b"}}, "driver 'fake' uses no shared resource"),
        ({"resources": {"b": {"channel": "can0"}}}, "[resources.b] key 'type': missing key"),
        ({"resources": {"b": {"type": "warp"}}}, "[resources.b] key 'type': unknown resource type 'warp'"),
        ({"resources": {"b": {"type": "bodyboard", "bitrate": -1}}}, "key 'bitrate': must be in [1000"),
        ({"resources": {"b": {"type": "bodyboard", "chanel": "x"}}}, "[resources.b] key 'chanel'"),
        ({"resources": {"b": 3}}, "[resources] key 'b': must be a table"),
        ({"leds": {"driver": "bodyboard", "resource": 7}}, "[leds] key 'resource': must be a string"),
    ],
)
def test_resource_config_mistakes_are_one_line_config_errors(tables: dict[str, object], message: str) -> None:
    with pytest.raises(ConfigError) as info:
        parse_config(tables, source="robot.toml")
    assert message in str(info.value) and "\n" not in str(info.value)


def test_a_server_that_dies_between_the_probe_and_the_connection_fails_the_open_at_once() -> None:
    """The link probes a network bus's server before python-can connects (python-can retries a
    refused connection in a busy loop for 10 s). A server dying right after the probe (the link
    reopens the bus the moment the old connection closes, while the killed server's listener is
    still closing) refused python-can's own connection, and the reader spun for 10 s at a whole
    core, starving the decision loop: now python-can makes one attempt, and the open fails at once
    (the link tries again at its own pace)."""
    listener = socket.create_server(("127.0.0.1", 0))
    host, port = listener.getsockname()[:2]

    def accept_the_probe_then_die() -> None:
        probe, _ = listener.accept()
        probe.close()
        listener.close()

    dying = threading.Thread(target=accept_the_probe_then_die)
    dying.start()
    params = BodyBoardParams(interface="socketcand", channel="can0", host=host, port=port, open_timeout_s=WAIT_S)
    started = time.monotonic()
    try:
        with pytest.raises(DeviceInitError, match="cannot open CAN interface 'socketcand'"):
            open_bus(params, "body")
    finally:
        dying.join(WAIT_S)
    assert time.monotonic() - started < 5.0  # python-can alone: 10 s of retries
