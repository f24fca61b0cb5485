"""A whole fake Mini in one call."""

from __future__ import annotations

from mini_hw.clock import SimulatedClock
from mini_hw.config import RobotConfig, parse_config
from mini_hw.robot import Robot


def fake_robot(clock: SimulatedClock | None = None, config: RobotConfig | None = None) -> Robot:
    """A robot whose every device is a fake on one simulated clock (not yet opened).

    ``config`` may set fake parameters (for instance ``[servos] fault = "frozen"``); it must not
    name real drivers.
    """
    cfg = config if config is not None else parse_config({}, source="<fake robot>")
    real = [
        f"{k} = {d.driver!r}" for k, d in cfg.devices.items() if not d.driver_class.__module__.startswith("hal_fakes")
    ]
    if real:
        raise ValueError(f"fake_robot() takes fakes only, the config names real drivers: {', '.join(real)}")
    return Robot.from_config(cfg, clock=clock if clock is not None else SimulatedClock())
