"""Every way out of the service ends in the same safe stop.

SIGTERM (``systemctl stop``), SIGINT (Ctrl-C) and SIGHUP (the terminal went away) only *request*
the stop (:class:`StopRequest`): the handler sets a flag, the decision loop sees it within its
wait slice and leaves through :func:`safe_stop`, the one path also taken after an uncaught
exception. The safe stop puts the robot in a state where nothing can hurt or stay lit: the
servos go to the rest pose, then torque off; the eyes open (neutral), the LEDs off, the tablet
cleared, the speaker silent. A second signal during the stop skips the rest pose (a person
wants it *now*) but never the torque-off. Each step is attempted whatever the previous one did.
"""

from __future__ import annotations

import logging
import signal
from collections.abc import Callable
from types import FrameType

from mini_hw.devices.eyes import Expression
from mini_hw.errors import HalError
from mini_hw.robot import Robot

log = logging.getLogger(__name__)

STOP_SIGNALS: tuple[signal.Signals, ...] = (signal.SIGTERM, signal.SIGINT, signal.SIGHUP)

REST_TIMEOUT_S = 2.5
"""Longest the rest pose may take: with the rest of the stop this stays well under systemd's 5 s."""


class StopRequest:
    """How many times the service was asked to stop, and by what."""

    def __init__(self) -> None:
        self.count = 0
        self.reason = ""

    def request(self, reason: str) -> None:
        self.count += 1
        if self.count == 1:
            self.reason = reason
        log.warning("stop requested (%s)%s", reason, "" if self.count == 1 else ": skipping the rest pose")

    @property
    def requested(self) -> bool:
        return self.count > 0

    @property
    def hurry(self) -> bool:
        """A second request came: skip what takes time (the rest pose), keep what keeps people safe."""
        return self.count > 1

    def install(self, signals: tuple[signal.Signals, ...] = STOP_SIGNALS) -> Callable[[], None]:
        """Handle ``signals`` by requesting a stop; returns a function restoring the old handlers."""

        def handler(signum: int, frame: FrameType | None) -> None:
            self.request(signal.Signals(signum).name)

        previous = {sig: signal.signal(sig, handler) for sig in signals}

        def restore() -> None:
            for sig, old in previous.items():
                signal.signal(sig, old)

        return restore


def _attempt(problems: list[str], what: str, action: Callable[[], object]) -> None:
    try:
        action()
    except HalError as exc:
        problems.append(f"{what}: {exc}")
        log.error("safe stop: %s failed: %s", what, exc)


def rest_servos(robot: Robot, stop: StopRequest, timeout_s: float = REST_TIMEOUT_S) -> None:
    """Move to the rest pose and wait until still, unless a second stop request comes."""
    servos, clock = robot.servos, robot.clock
    if stop.hurry:
        return
    servos.move(servos.rest_pose())
    until = clock.now() + timeout_s
    while not stop.hurry and servos.is_moving():
        if clock.now() >= until:
            log.warning("safe stop: the servos did not reach the rest pose within %.1f s", timeout_s)
            return
        clock.sleep(0.02)


def safe_stop(robot: Robot, stop: StopRequest) -> list[str]:
    """Rest pose then torque off, eyes neutral, LEDs off, tablet cleared, speaker silent, every
    device closed. Returns the problems met (also logged); never raises a device error."""
    problems: list[str] = []
    if robot.servos.is_open:
        _attempt(problems, "rest pose", lambda: rest_servos(robot, stop))
        _attempt(problems, "torque off", lambda: robot.servos.set_torque(False))
    if robot.speaker.is_open:
        _attempt(problems, "speaker stop", robot.speaker.stop)
    if robot.eyes.is_open:
        _attempt(problems, "eyes neutral", lambda: robot.eyes.show(Expression.OPEN))
    if robot.leds.is_open:
        _attempt(problems, "LEDs off", robot.leds.all_off)
    if robot.tablet.is_open:
        _attempt(problems, "tablet clear", robot.tablet.clear)
    if robot.servos.is_open and any(p.startswith("torque off") for p in problems):
        _attempt(problems, "torque off (second try)", lambda: robot.servos.set_torque(False))
    _attempt(problems, "close", lambda: robot.close(rest=False))
    return problems
