"""The body-board part of ``configs/mini.toml`` opens and works, pointed at the emulator."""

from __future__ import annotations

import tomllib
from pathlib import Path

from hal_fakes.emulators.bodyboard import BodyBoardEmulator
from mini_hw.clock import SimulatedClock
from mini_hw.config import parse_config
from mini_hw.devices import RGB

CONFIG = Path(__file__).resolve().parents[3] / "configs" / "mini.toml"


def test_touch_and_leds_of_the_example_config_share_one_board(
    channel: str, clock: SimulatedClock, emulator: BodyBoardEmulator
) -> None:
    data = tomllib.loads(CONFIG.read_text(encoding="utf-8"))
    body = {kind: {**data[kind], "interface": "virtual", "channel": channel} for kind in ("touch", "leds")}
    cfg = parse_config(body, source=str(CONFIG))
    touch = cfg.devices["touch"].driver_class(cfg.devices["touch"].params, clock=clock, name="touch")
    leds = cfg.devices["leds"].driver_class(cfg.devices["leds"].params, clock=clock, name="leds")
    with touch, leds:
        assert touch.pads == ("head", "belly", "left_arm", "right_arm")
        assert touch.health().ok and leds.health().ok
        leds.set_heart(RGB(255, 0, 40), 60)
        leds.set_mouth(4, RGB(0, 200, 255))
        assert leds.state().mouth_level == 4
        # Each command was acknowledged by the board, which now shows it.
        assert (emulator.leds.heart, emulator.leds.mouth_level) == (RGB(255, 0, 40), 4)
