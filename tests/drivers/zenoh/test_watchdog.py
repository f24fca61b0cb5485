"""A client that vanishes mid-move (SIGKILL, or frozen by SIGSTOP past its ``client_timeout_s``)
leaves the served robot safe: the server's watchdog sends the servos to rest, turns their torque
off and every output off; a returning client's next move gets torque back."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from drivers.zenoh.outputs import ZenohLeds, ZenohServos
from mini_hw.devices.leds import OFF
from tests.drivers.zenoh.served import ROOT, ServedRobot, eventually, free_port

CLIENT = """
import json, sys
from drivers.zenoh.link import ZenohParams
from drivers.zenoh.outputs import ZenohLeds, ZenohServos
from mini_hw.devices.leds import RGB
params = ZenohParams(**json.loads(sys.argv[1]))
servos, leds = ZenohServos(params, name="servos"), ZenohLeds(params, name="leds")
servos.open(); leds.open()
leds.set_heart(RGB(255, 0, 0))
servos.move({j: c.min_deg + 0.9 * (c.max_deg - c.min_deg) for j, c in servos.joints.items()}, speed_dps=2.0)
print("moving", flush=True)
sys.stdin.read()
"""




@pytest.fixture
def served(tmp_path: Path, request: pytest.FixtureRequest) -> Iterator[ServedRobot]:
    """A robot of its own per test: each test counts the robot's safe stops from zero."""
    robot = ServedRobot(robot=f"watchdog-{request.node.callspec.id.lower()}", port=free_port())
    robot.start(tmp_path)
    try:
        yield robot
    finally:
        robot.close()


@pytest.mark.parametrize("vanish", [signal.SIGKILL, signal.SIGSTOP], ids=["killed", "frozen"])
def test_a_client_lost_mid_move_leaves_the_robot_torque_off_and_a_returning_client_drives_again(
    served: ServedRobot, vanish: signal.Signals
) -> None:
    params = {"robot": served.robot, "connect": served.endpoint, "secret_file": served.secret_file,
              "connect_timeout_s": 15.0, "timeout_s": 5.0, "client_timeout_s": 1.0}
    client = subprocess.Popen([sys.executable, "-c", CLIENT, json.dumps(params)], cwd=ROOT, stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert client.stdout is not None
        assert client.stdout.readline().strip() == "moving", client.stderr.read() if client.stderr else ""
        assert all(served.world("servos", "torque").values())
        assert served.status()["watchdog"]["driving"] == 2  # its servos and its leds
        # SIGKILL: no goodbye, its Zenoh links just close; SIGSTOP: the links stay open but silent
        client.send_signal(vanish)
        assert eventually(lambda: not any(served.world("servos", "torque").values()), 20.0)
        assert eventually(lambda: served.status()["watchdog"]["safe_stops"] == 1, 10.0)
    finally:
        client.kill()
        client.wait(10)

    status = served.status()
    assert status["watchdog"]["servos_released"] is True
    assert "torque off by the watchdog" in status["devices"]["servos"]["detail"]

    with ZenohServos(served.params(), name="servos") as servos, ZenohLeds(served.params(), name="leds") as leds:
        rest = servos.rest_pose()
        assert all(abs(servos.positions()[j] - rest[j]) < 1.0 for j in rest)  # it went to rest first
        assert leds.state().heart == OFF  # the heart the vanished client lit is off
        joint = next(iter(rest))
        cfg = servos.joints[joint]
        target = rest[joint] + 10.0 if rest[joint] + 10.0 <= cfg.max_deg else rest[joint] - 10.0
        servos.move({joint: target}, speed_dps=5.0)
        assert all(served.world("servos", "torque").values())  # the next move turned torque back on
        assert servos.is_moving(joint)
        assert served.status()["watchdog"]["servos_released"] is False
