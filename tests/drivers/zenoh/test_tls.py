"""The robot on TLS with mutual authentication and access control: the right certificate gets in,
any other is refused (certificates made here with openssl)."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from drivers.zenoh.outputs import ZenohLeds
from mini_hw.errors import DeviceInitError
from tests.drivers.zenoh import pki
from tests.drivers.zenoh.served import ServedRobot, free_port

pytestmark = pytest.mark.skipif(pki.OPENSSL is None, reason="the openssl command is needed to make certificates")


@dataclass
class TlsRobot:
    served: ServedRobot
    endpoint: str
    good: Path
    intruder: Path
    unlisted: Path


@pytest.fixture(scope="module")
def tls_robot(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TlsRobot]:
    d = tmp_path_factory.mktemp("pki")
    ca = pki.make_ca(d, "lab-ca")
    pki.make_ca(d, "rogue-ca")
    robot_cert = pki.make_cert(d, "lab-ca", "robot")
    allowed = ["robot", "workstation"]
    server_cfg = pki.tls_config(d / "robot.json5", ca, *robot_cert, allowed_names=allowed)
    good = pki.tls_config(d / "workstation.json5", ca, *pki.make_cert(d, "lab-ca", "workstation"))
    intruder = pki.tls_config(d / "intruder.json5", ca, *pki.make_cert(d, "rogue-ca", "intruder"))
    unlisted = pki.tls_config(d / "visitor.json5", ca, *pki.make_cert(d, "lab-ca", "visitor"))
    port = free_port()
    endpoint = f"tls/127.0.0.1:{port}"
    served = ServedRobot(robot="tls-robot", port=port, zenoh_config=str(server_cfg), endpoint_override=endpoint,
                         session_config=str(good))
    served.start(tmp_path_factory.mktemp("tls-logs"))
    try:
        yield TlsRobot(served, endpoint, good, intruder, unlisted)
    finally:
        served.close()


def test_client_with_the_labs_certificate_reaches_the_robot(tls_robot: TlsRobot) -> None:
    params = tls_robot.served.params(zenoh_config=str(tls_robot.good))
    with ZenohLeds(params, name="leds") as leds:
        leds.set_mouth(5)
        assert leds.health().ok


@pytest.mark.parametrize("who", ["intruder", "unlisted", "plain"])
def test_client_without_the_right_certificate_is_refused(tls_robot: TlsRobot, who: str) -> None:
    if who == "plain":  # no TLS at all, on the TLS port
        params = tls_robot.served.params(connect=tls_robot.endpoint.replace("tls/", "tcp/"), connect_timeout_s=2.0)
    else:
        config = tls_robot.intruder if who == "intruder" else tls_robot.unlisted
        params = tls_robot.served.params(zenoh_config=str(config), connect_timeout_s=2.0)
    leds = ZenohLeds(params, name="leds")
    with pytest.raises(DeviceInitError, match="not seen"):
        leds.open()
    assert not leds.is_open
