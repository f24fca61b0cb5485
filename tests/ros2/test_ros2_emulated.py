"""``mini ros2`` as a process on the whole emulated robot (no device a fake), seen and driven by
zenoh-ros2-sdk: joint states from the Dynamixel emulator, a joint goal that moves it, a touch and
the DS325's frames; with ``--dms`` the DMS's state, ROS4HRI of a user who sits down, ``/say``
reaching espeak, the service; every run ended by SIGTERM with every servo's Torque Enable 0 read
over the emulator's serial link."""

from __future__ import annotations

import math
import re
import signal
from pathlib import Path

import numpy as np
import pytest

from hal_fakes.emulators.robot import EmulatedRobot
from mini_hw.cli import main
from mini_hw.recording import read_json_topics
from mini_hw.ros2.names import EntityKind, entity_pattern
from mini_hw.ros2.typesupport import shipped
from mini_hw.zenoh_session.secret import load_or_create_secret_file
from tests.drivers.zenoh.served import eventually, free_port
from tests.ros2.peer import Peer
from tests.service.procs import MiniRun
from tests.service.test_service_emulated import (  # noqa: F401 - emulated: the emulated robot (a module fixture)
    SERVO_IDS,
    emulated,
    safe_stop_s,
    torque_over_the_wire,
)
from tests.system import needs

pytest.importorskip("zenoh_ros2_sdk", reason="needs zenoh-ros2-sdk (pip install -e '.[test]')")

pytestmark = [pytest.mark.slow, needs("sox")]  # the emulated robot's speaker plays to sox; `-m slow`, run by .ci/run


def start(config: Path, tmp_path: Path, *extra: str) -> tuple[MiniRun, Peer]:
    port, domain = free_port(), 7
    secret_file = tmp_path / "ros2.secret"
    secret = load_or_create_secret_file(secret_file)
    run = MiniRun("--config", str(config), "--listen", f"tcp/127.0.0.1:{port}", "--secret-file", str(secret_file),
                  "--domain", str(domain), "--log-level", "debug", *extra, command="ros2")  # fmt: skip
    run.wait_for(r"ros2: domain \d+ via", timeout=90)
    return run, Peer(port, secret, domain)


ROI = "hri_msgs/msg/NormalizedRegionOfInterest2D"


def publishers_of(peer: Peer, topic: str, msgtype: str) -> int:
    """How many publishers of ``topic`` the ROS graph has: their liveliness tokens (rmw_zenoh's)."""
    message = shipped().message(msgtype)
    pattern = entity_pattern(peer.domain, EntityKind.PUBLISHER, topic, message.dds_name, message.type_hash)
    return sum(reply.ok is not None for reply in peer.session.liveliness.get(pattern, timeout=2.0))


def stop_safely(run: MiniRun, robot: EmulatedRobot) -> None:
    run.proc.send_signal(signal.SIGTERM)
    assert run.finish(timeout=30) == 0, run.stderr
    assert "stop requested (SIGTERM)" in run.stderr and "Traceback" not in run.stderr
    assert re.search(r"robot made safe and closed: (rest pose, )?torque off \(5 joints\)", run.stderr), run.stderr
    assert safe_stop_s(run.stderr) < 5.0, run.stderr
    assert torque_over_the_wire(robot.dir / "servos") == dict.fromkeys(SERVO_IDS, 0)


def test_joint_states_a_goal_a_touch_and_the_cameras_frames(emulated: tuple[EmulatedRobot, Path],  # noqa: F811
                                                            tmp_path: Path) -> None:  # fmt: skip
    robot, config = emulated
    run, peer = start(config, tmp_path)
    try:
        joints = peer.subscribe("/joint_states", "sensor_msgs/msg/JointState")
        touch = peer.subscribe("/touch/head", "std_msgs/msg/Bool")
        colour = peer.subscribe("/camera/color/image_raw", "sensor_msgs/msg/Image")
        depth = peer.subscribe("/camera/depth/image_raw", "sensor_msgs/msg/Image")
        diagnostics = peer.subscribe("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray")
        names = joints.wait(3, timeout=60)[-1].name
        assert names == ["base", "left_arm", "right_arm", "head_pan", "head_tilt"]
        # every device OK, but the web tablet, which no browser has opened: ERROR with its own line
        status = {s.name: s for s in diagnostics.wait(1, timeout=30, where=lambda m: all(
            s.level == 0 for s in m.status if s.name != "mini/tablet"))[-1].status}  # fmt: skip
        assert status["mini/tablet"].level == 2 and "browser" in status["mini/tablet"].message
        assert status["mini/servos"].hardware_id == "DynamixelServos"
        goal = math.radians(20.0)
        peer.publisher("/joint_goals", "sensor_msgs/msg/JointState").publish(
            header=peer.header(), name=["head_pan"], position=np.array([goal]),
            velocity=np.array([math.radians(90.0)]), effort=np.empty(0),
        )
        joints.wait(1, timeout=30, where=lambda m: abs(m.position[names.index("head_pan")] - goal) < math.radians(1.0))
        assert main(["emu", "--dir", str(robot.dir), "touch", "head", "--hold", "0.3"]) == 0
        assert [m.data for m in touch.wait(2, timeout=30)][:2] == [True, False]
        c, d = colour.wait(1, timeout=30)[-1], depth.wait(1, timeout=30)[-1]
        assert (c.encoding, c.width, c.height) == ("bgr8", 1280, 720)
        assert (d.encoding, d.width, d.height) == ("16UC1", 320, 240)
        mm = np.frombuffer(d.data, "<u2")
        assert mm.max() <= 1500 and mm.any()  # millimetres after calibration (the emulated room)
    finally:
        peer.close()
        try:
            stop_safely(run, robot)
        finally:
            run.kill()


@needs("espeak-ng")
def test_with_the_dms_state_ros4hri_say_and_the_service(
    emulated: tuple[EmulatedRobot, Path], tmp_path: Path  # noqa: F811 - the fixture imported above
) -> None:
    robot, config = emulated
    record = tmp_path / "run.mcap"
    run, peer = start(config, tmp_path, "--dms", "--db", str(tmp_path / "l.sqlite"), "--record", str(record))
    try:
        state = peer.subscribe("/dms/state", "mini_msgs/msg/DmsState")
        tracked = peer.subscribe("/humans/persons/tracked", "hri_msgs/msg/IdsList")
        bodies = peer.subscribe("/humans/bodies/tracked", "hri_msgs/msg/IdsList")
        faces = peer.subscribe("/humans/faces/tracked", "hri_msgs/msg/IdsList")
        engagement = peer.subscribe("/humans/persons/anonymous_person/engagement_status",
                                    "hri_msgs/msg/EngagementLevel")
        state.wait(2, timeout=90)
        peer.publisher("/say", "std_msgs/msg/String").publish(data="hola desde ROS")
        assert main(["emu", "--dir", str(robot.dir), "user", "room"]) == 0  # in the room: a face, far
        face = faces.wait(1, timeout=60, where=lambda m: bool(m.ids))[-1].ids[0]
        box = peer.subscribe(f"/humans/faces/{face}/roi", "hri_msgs/msg/NormalizedRegionOfInterest2D").wait(1)[0]
        assert 0.0 <= box.xmin < box.xmax <= 1.0 and 0.0 <= box.ymin < box.ymax <= 1.0
        assert publishers_of(peer, f"/humans/faces/{face}/roi", ROI) == 1
        assert main(["emu", "--dir", str(robot.dir), "user", "seated"]) == 0  # the face leaves the view
        faces.wait(1, timeout=60, where=lambda m: face not in m.ids)
        # A face that is gone takes its ROI topic with it: no publisher left in the ROS graph (with a
        # new id for every face seen, the ones that stayed would pile up over hours).
        assert eventually(lambda: publishers_of(peer, f"/humans/faces/{face}/roi", ROI) == 0, 10.0)
        tracked.wait(1, timeout=60, where=lambda m: m.ids == ["anonymous_person"])
        engagement.wait(1, timeout=60, where=lambda m: m.level in (2, 3))  # ENGAGING, then ENGAGED
        bodies.wait(1, timeout=30, where=lambda m: bool(m.ids))  # the torso in the DS325's depth
        reply = peer.client("/dms/rest", "std_srvs/srv/Trigger").call()
        assert reply is not None and reply.success, reply
    finally:
        peer.close()
        assert main(["emu", "--dir", str(robot.dir), "user", "away"]) == 0
        try:
            stop_safely(run, robot)
        finally:
            run.kill()
    said = read_json_topics(record, ["/speaker/utterance"])["/speaker/utterance"]
    assert any(m.get("say") == "hola desde ROS" for _, m in said), said  # through espeak, on the robot's thread
