"""``mini ros2`` on the robot of fakes, through ``mini_hw.cli.main``, seen and driven by an
independent ROS 2 node (zenoh-ros2-sdk) and decoded by rosbags; every run ends with a SIGTERM
that must take the safe stop (torque off for every joint, exit 0)."""

from __future__ import annotations

import math
import shutil
import threading
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import zenoh

from mini_hw.devices.tablet import MenuContent
from mini_hw.zenoh_session.session import zenoh_config
from tests.drivers.zenoh.served import eventually
from tests.ros2.harness import Ros2Run, run_ros2
from tests.ros2.peer import INTERFACES, Peer

pytest.importorskip("zenoh_ros2_sdk", reason="needs zenoh-ros2-sdk (pip install -e '.[test]')")

JOINTS = ["base", "left_arm", "right_arm", "head_pan", "head_tilt"]
FAST_DMS = Path(__file__).resolve().parents[1] / "service" / "fast-dms.toml"


class RawCapture:
    """Every sample of the robot's domain, by key, from a plain Zenoh session (no ROS layer)."""

    def __init__(self, run: Ros2Run) -> None:
        self.samples: dict[str, list[bytes]] = {}
        self.priorities: dict[str, set[str]] = {}
        """The Zenoh priorities each key's samples came at (``str(zenoh.Priority)``: it is not hashable)."""
        self._lock = threading.Lock()
        self.session = zenoh.open(zenoh_config(connect=[f"tcp/127.0.0.1:{run.port}"], secret=run.secret))
        self.sub = self.session.declare_subscriber(f"{run.domain}/**", self._on_sample)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        with self._lock:
            self.samples.setdefault(str(sample.key_expr), []).append(sample.payload.to_bytes())
            self.priorities.setdefault(str(sample.key_expr), set()).add(str(sample.priority))

    def snapshot(self) -> dict[str, list[bytes]]:
        """What arrived so far (samples keep arriving on Zenoh's thread meanwhile)."""
        with self._lock:
            return {key: list(payloads) for key, payloads in self.samples.items()}

    def close(self) -> None:
        self.sub.undeclare()
        self.session.close()


def decode_all(samples: dict[str, list[bytes]], domain: int) -> dict[str, list[Any]]:
    """Each topic's messages decoded by rosbags: its own Jazzy definitions for the standard types,
    the shipped ones for hri_msgs and mini_msgs. The type comes from the key expression
    (``<domain>/<topic>/<pkg>::msg::dds_::<Name>_/<hash>``). Each payload is also exactly what
    rosbags serialises for the message it decodes to (the node writes the images, joint states and
    camera_info without rosbags: ``mini_hw/ros2/cdr.py``)."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    extra: dict[str, Any] = {}
    for package in ("hri_msgs", "mini_msgs"):
        for f in (INTERFACES / package / "msg").glob("*.msg"):
            extra.update(get_types_from_msg(f.read_text(), f"{package}/msg/{f.stem}"))
    store.register(extra)
    decoded: dict[str, list[Any]] = {}
    for key, payloads in samples.items():
        parts = key.split("/")
        assert parts[0] == str(domain) and parts[-1].startswith("RIHS01_"), key
        package, _, _, name = parts[-2].split("::")
        msgtype = f"{package}/msg/{name.rstrip('_')}"
        topic = "/" + "/".join(parts[1:-2])
        decoded[topic] = [store.deserialize_cdr(p, msgtype) for p in payloads]
        for payload, message in zip(payloads, decoded[topic], strict=True):  # the bytes are rosbags' own
            assert bytes(store.serialize_cdr(message, msgtype, little_endian=True)) == payload, topic
    return decoded


def string(peer: Peer, topic: str) -> Any:
    return peer.publisher(topic, "std_msgs/msg/String")


def test_a_ros2_peer_sees_decodes_and_drives_every_device(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    result: dict[str, Any] = {}

    def scenario(peer: Peer, run: Ros2Run) -> None:
        robot = run.robot
        assert robot is not None
        raw = RawCapture(run)
        try:
            subs = {topic: peer.subscribe(topic, msgtype) for topic, msgtype in [
                ("/joint_states", "sensor_msgs/msg/JointState"),
                ("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray"),
                ("/touch/head", "std_msgs/msg/Bool"),
                ("/voice/is_speaking", "std_msgs/msg/Bool"),
                ("/tablet/choice", "std_msgs/msg/String"),
                ("/camera/color/image_raw", "sensor_msgs/msg/Image"),
                ("/camera/depth/image_raw", "sensor_msgs/msg/Image"),
                ("/camera/color/camera_info", "sensor_msgs/msg/CameraInfo"),
                ("/commands/refused", "std_msgs/msg/String"),
            ]}  # fmt: skip
            joints = subs["/joint_states"].wait(5)[-1]
            assert joints.name == JOINTS
            expected = robot.servos.positions()
            assert np.allclose(joints.position, [math.radians(expected[j]) for j in JOINTS], atol=1e-6)
            statuses = {s.name: s for s in subs["/diagnostics"].wait(1)[-1].status}
            assert set(statuses) == {f"mini/{k}" for k in robot.devices}
            assert all(s.level == 0 for s in statuses.values()), statuses
            # the world: a touch, speech, a tablet choice
            robot.touch.tap("head")  # type: ignore[attr-defined]
            assert [m.data for m in subs["/touch/head"].wait(2)][:2] == [True, False]
            robot.voice.start_speech()  # type: ignore[attr-defined]
            subs["/voice/is_speaking"].wait(1, where=lambda m: m.data)
            robot.tablet.show(MenuContent("play?", ("yes", "no")))
            robot.tablet.choose(1)  # type: ignore[attr-defined]
            assert subs["/tablet/choice"].wait(1)[0].data == "no"
            colour = subs["/camera/color/image_raw"].wait(2)[-1]
            depth = subs["/camera/depth/image_raw"].wait(2)[-1]
            info = robot.camera.info
            assert (colour.encoding, colour.width, colour.height) == ("bgr8", *info.color_size)
            assert (depth.encoding, depth.width, depth.height) == ("16UC1", *info.depth_size)
            assert subs["/camera/color/camera_info"].wait(1)[-1].width == info.color_size[0]
            # commands
            string(peer, "/say").publish(data="hola, soy Mini")
            assert eventually(lambda: "hola, soy Mini" in run.said(), 20.0), run.seen
            goals = peer.publisher("/joint_goals", "sensor_msgs/msg/JointState")
            goals.publish(header=peer.header(), name=["head_pan"], position=np.array([0.3]), velocity=np.array([1.0]),
                          effort=np.empty(0))  # fmt: skip
            assert eventually(lambda: any(abs(m.get("goal_deg", {}).get("head_pan", 99) - math.degrees(0.3)) < 1e-6
                                          for _, m in run.seen.get("/servos/state", [])), 20.0)  # fmt: skip
            goals.publish(header=peer.header(), name=["head_pan"], position=np.array([3.0]), velocity=np.empty(0),
                          effort=np.empty(0))  # fmt: skip
            refused = subs["/commands/refused"].wait(1)[0].data  # behind the images (Publisher's ``bulk``)
            assert refused.startswith("/joint_goals: ") and "head_pan" in refused
            string(peer, "/eyes/expression").publish(data="happy")
            assert eventually(lambda: any("happy" in str(m) for _, m in run.seen.get("/eyes/expression", [])), 20.0)
            peer.publisher("/leds/heart", "std_msgs/msg/ColorRGBA").publish(r=1.0, g=0.0, b=0.0, a=1.0)
            red = {"r": 255, "g": 0, "b": 0}
            assert eventually(lambda: any(m["heart"] == red for _, m in run.seen.get("/leds/state", [])), 20.0)
            peer.publisher("/leds/cheeks", "std_msgs/msg/ColorRGBA").publish(r=0.0, g=0.0, b=1.0, a=1.0)
            blue = {"r": 0, "g": 0, "b": 255}
            assert eventually(lambda: any(m["left_cheek"] == m["right_cheek"] == blue
                                          for _, m in run.seen.get("/leds/state", [])), 20.0)  # fmt: skip
            reply = peer.client("/dms/rest", "std_srvs/srv/Trigger").call()
            assert reply is not None and reply.success, reply
            result["decoded"] = decode_all(raw.snapshot(), run.domain)
            result["priorities"] = dict(raw.priorities)
        finally:
            raw.close()

    run = run_ros2(monkeypatch, tmp_path, scenario, "--joint-rate", "20")
    assert run.code == 0
    assert run.torque() == dict.fromkeys(JOINTS, False)  # the SIGTERM's safe stop: torque off for every joint
    decoded = result["decoded"]
    for topic in ("/joint_states", "/diagnostics", "/touch/head", "/voice/is_speaking", "/tablet/choice",
                  "/camera/color/image_raw", "/camera/depth/image_raw", "/camera/color/camera_info",
                  "/camera/depth/camera_info", "/commands/refused", "/humans/voices/tracked",
                  "/humans/voices/voice1/is_speaking"):  # fmt: skip
        assert decoded.get(topic), f"rosbags decoded nothing on {topic}: {sorted(decoded)}"
    assert decoded["/joint_states"][0].name == JOINTS
    assert decoded["/humans/voices/tracked"][-1].ids == ["voice1"]
    # The images go in Zenoh's low-priority queue, every other topic in rmw_zenoh's own: a congested
    # image stream never makes Zenoh drop a small message queued behind it (a refusal, a touch).
    by_topic = {"/" + "/".join(key.split("/")[1:-2]): p for key, p in result["priorities"].items() if "/@" not in key}
    images = {"/camera/color/image_raw", "/camera/depth/image_raw"}
    assert {t: by_topic[t] for t in images} == dict.fromkeys(images, {str(zenoh.Priority.DATA_LOW)}), by_topic
    others = {t: p for t, p in by_topic.items() if t not in images}
    assert "/commands/refused" in others and "/touch/head" in others, sorted(by_topic)
    assert others == dict.fromkeys(others, {str(zenoh.Priority.DATA)}), others


def test_with_the_dms_a_peer_sees_its_state_and_changes_the_user(monkeypatch: pytest.MonkeyPatch,
                                                                  tmp_path: Path) -> None:  # fmt: skip
    config = tmp_path / "fast.toml"
    shutil.copy(FAST_DMS, config)
    seen: dict[str, Any] = {}

    def scenario(peer: Peer, run: Ros2Run) -> None:
        raw = RawCapture(run)
        try:
            state = peer.subscribe("/dms/state", "mini_msgs/msg/DmsState")
            persons = peer.subscribe("/humans/persons/known", "hri_msgs/msg/IdsList")
            faces = peer.subscribe("/humans/faces/tracked", "hri_msgs/msg/IdsList")
            first = state.wait(3)[-1]
            assert first.user_id == "default" and first.drive_names and len(first.drives) == len(first.drive_names)
            reply = peer.client("/dms/set_user", "mini_msgs/srv/SetUser").call(user_id="ana")
            assert reply is not None and reply.success, reply
            state.wait(1, where=lambda m: m.user_id == "ana")
            persons.wait(1, where=lambda m: "ana" in m.ids)
            faces.wait(1)
            bad = peer.client("/dms/set_user", "mini_msgs/srv/SetUser").call(user_id="")
            assert bad is not None and not bad.success and "user id" in bad.message
            seen["decoded"] = decode_all(raw.snapshot(), run.domain)
        finally:
            raw.close()

    run = run_ros2(monkeypatch, tmp_path, scenario, "--config", str(config), "--dms", "--db",
                   str(tmp_path / "learning.sqlite"), "--seed", "0")  # fmt: skip
    assert run.code == 0
    assert run.torque() and not any(run.torque().values())
    decoded = seen["decoded"]
    for topic in ("/dms/state", "/humans/faces/tracked", "/humans/bodies/tracked", "/humans/persons/tracked",
                  "/humans/persons/known"):  # fmt: skip
        assert decoded.get(topic), f"rosbags decoded nothing on {topic}: {sorted(decoded)}"
    assert {m.user_id for m in decoded["/dms/state"]} >= {"ana"}


def test_the_robot_joins_a_router_and_a_client_of_the_router_sees_it(monkeypatch: pytest.MonkeyPatch,
                                                                      tmp_path: Path) -> None:  # fmt: skip
    """``--connect``: the robot presents the secret to a router that requires it (rmw_zenohd's place);
    the peer, a client of the router, gets /joint_states and /say through it."""

    def scenario(peer: Peer, run: Ros2Run) -> None:
        assert peer.subscribe("/joint_states", "sensor_msgs/msg/JointState").wait(3, timeout=30)[-1].name == JOINTS
        string(peer, "/say").publish(data="por el router")
        assert eventually(lambda: "por el router" in run.said(), 20.0), run.seen

    run = run_ros2(monkeypatch, tmp_path, scenario, router=True)
    assert run.code == 0 and not any(run.torque().values())
