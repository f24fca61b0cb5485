"""The HAL-to-ROS mappings of dms/ros2/messages.py and hri.py, each serialised to CDR and read
back by rosbags (the decoder ``ros2 bag`` tools use), with the values a ROS user expects."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from dms.ros2 import hri
from dms.ros2.messages import (
    JointStates,
    camera_info,
    color_image,
    depth_image,
    diagnostics,
    joint_goals,
    stamp,
)
from dms.user_position import UserPosition
from mini_hw.device import DeviceHealth
from mini_hw.ros2.cdr import ImageCdr, StampedCdr, stamp_parts
from tests.ros2.types import ros_types

TYPES = ros_types()


def roundtrip(message: Any) -> Any:
    """Serialise ``message`` to CDR and decode it again with rosbags."""
    store = TYPES.store
    name = message.__msgtype__
    return store.deserialize_cdr(store.serialize_cdr(message, name), name)


def decode(cdr: bytes | bytearray, name: str) -> Any:
    """rosbags' reading of CDR the node writes directly (:mod:`mini_hw.ros2.cdr`)."""
    return TYPES.store.deserialize_cdr(bytes(cdr), name)


def test_joint_state_is_radians_in_joint_order_and_decodes() -> None:
    joint_states = JointStates()
    angles = {"base": 90.0, "head_pan": -30.0, "left_arm": 0.0}
    msg = decode(joint_states.cdr(12.5, angles), "sensor_msgs/msg/JointState")
    assert msg.name == ["base", "head_pan", "left_arm"]
    assert np.allclose(msg.position, [math.pi / 2, -math.pi / 6, 0.0])
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 500_000_000)
    assert len(msg.velocity) == 0 and len(msg.effort) == 0
    # the next reading, of other joints, is written afresh (not into the first joints' template)
    msg = decode(joint_states.cdr(13.0, {"head_tilt": 45.0}), "sensor_msgs/msg/JointState")
    assert msg.name == ["head_tilt"] and np.allclose(msg.position, [math.pi / 4])
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id) == (13, 0, "")


@given(st.floats(min_value=0, max_value=1e9, allow_nan=False))
def test_stamps_are_the_clock_seconds_split_into_sec_and_nanosec(t: float) -> None:
    s = stamp(TYPES.types, t)
    assert 0 <= s.nanosec < 1_000_000_000
    assert abs(s.sec + s.nanosec * 1e-9 - t) <= 1e-9 * max(1.0, t)


def test_a_goal_gives_the_hal_degrees_and_the_slowest_speed() -> None:
    goal = TYPES.types["sensor_msgs/msg/JointState"](
        header=TYPES.types["std_msgs/msg/Header"](stamp=stamp(TYPES.types, 0), frame_id=""),
        name=["head_pan", "base"], position=np.array([math.pi / 4, -math.pi / 2]),
        velocity=np.array([1.0, 0.5]), effort=np.empty(0),
    )  # fmt: skip
    targets, speed = joint_goals(roundtrip(goal))
    assert targets == pytest.approx({"head_pan": 45.0, "base": -90.0})
    assert speed == pytest.approx(math.degrees(0.5))


@pytest.mark.parametrize(("names", "positions", "velocities", "why"), [
    ([], [], [], "names no joint"),
    (["base"], [0.0, 1.0], [], "1 names but 2 positions"),
    (["base", "base"], [0.0, 1.0], [], "twice"),
    (["base"], [0.0], [1.0, 2.0], "velocities"),
    (["base"], [0.0], [0.0], "> 0 rad/s"),
    (["base"], [0.0], [float("nan")], "finite"),
])  # fmt: skip
def test_a_malformed_goal_is_one_clear_error(names: list[str], positions: list[float], velocities: list[float],
                                             why: str) -> None:  # fmt: skip
    goal = TYPES.types["sensor_msgs/msg/JointState"](
        header=TYPES.types["std_msgs/msg/Header"](stamp=stamp(TYPES.types, 0), frame_id=""), name=names,
        position=np.array(positions), velocity=np.array(velocities), effort=np.empty(0),
    )  # fmt: skip
    with pytest.raises(ValueError, match=why):
        joint_goals(goal)


def test_colour_is_bgr8_and_depth_16uc1_millimetres() -> None:
    color = np.arange(4 * 6 * 3, dtype=np.uint8).reshape(4, 6, 3)
    depth = np.array([[0, 200, 1500], [65535, 1, 999]], dtype=np.uint16)
    c = decode(color_image(ImageCdr(), 1.0, color), "sensor_msgs/msg/Image")
    d = decode(depth_image(ImageCdr(), 1.0, depth), "sensor_msgs/msg/Image")
    assert (c.encoding, c.width, c.height, c.step, c.is_bigendian) == ("bgr8", 6, 4, 18, 0)
    assert np.array_equal(np.frombuffer(c.data, np.uint8).reshape(4, 6, 3), color)
    assert (d.encoding, d.width, d.height, d.step) == ("16UC1", 3, 2, 6)
    assert np.array_equal(np.frombuffer(d.data, "<u2").reshape(2, 3), depth)
    assert c.header.frame_id == "camera_color_optical_frame" and d.header.frame_id == "camera_depth_optical_frame"
    assert (c.header.stamp.sec, c.header.stamp.nanosec) == (1, 0)
    # a view of a bigger image (not contiguous) goes out as its own pixels
    view = np.arange(8 * 12 * 3, dtype=np.uint8).reshape(8, 12, 3)[::2, ::2]
    v = decode(color_image(ImageCdr(), 2.0, view), "sensor_msgs/msg/Image")
    assert (v.width, v.height, v.step) == (6, 4, 18) and np.array_equal(v.data.reshape(4, 6, 3), view)


def test_camera_info_is_the_pinhole_of_the_field_of_view() -> None:
    info = roundtrip(camera_info(TYPES.types, 0.0, (320, 240), (74.0, 58.0), "camera_depth_optical_frame"))
    fx, fy = info.k[0], info.k[4]
    assert 2 * math.degrees(math.atan(160 / fx)) == pytest.approx(74.0)
    assert 2 * math.degrees(math.atan(120 / fy)) == pytest.approx(58.0)
    assert (info.width, info.height, info.k[2], info.k[5], info.k[8]) == (320, 240, 159.5, 119.5, 1.0)
    assert list(info.p[:3]) == [fx, 0.0, 159.5] and info.distortion_model == "plumb_bob"


@given(st.floats(min_value=0, max_value=2e9, allow_nan=False))
def test_camera_info_restamped_is_the_camera_info_of_that_stamp(t: float) -> None:
    """What the node sends each frame: the CDR of camera_info at 0 s with the frame's stamp written in."""
    store, name = TYPES.store, "sensor_msgs/msg/CameraInfo"
    at_zero = store.serialize_cdr(camera_info(TYPES.types, 0.0, (640, 480), (70.0, 55.0), "f"), name)
    expected = store.serialize_cdr(camera_info(TYPES.types, t, (640, 480), (70.0, 55.0), "f"), name)
    assert bytes(StampedCdr(at_zero).write(*stamp_parts(t))) == bytes(expected)


def test_diagnostics_has_one_status_per_device_ok_error_or_stale_when_absent() -> None:
    health = {"servos": DeviceHealth(True, ""), "eyes": DeviceHealth(False, "left eye: no answer"),
              "tablet": DeviceHealth(False, "absent: the config has no [tablet] table")}  # fmt: skip
    msg = roundtrip(diagnostics(TYPES.types, 3.0, health, {"servos": "DynamixelServos", "eyes": "GoldeloxEyes"}))
    by_name = {s.name: s for s in msg.status}
    assert set(by_name) == {"mini/servos", "mini/eyes", "mini/tablet"}
    assert [by_name[n].level for n in ("mini/servos", "mini/eyes", "mini/tablet")] == [0, 2, 3]
    assert by_name["mini/eyes"].message == "left eye: no answer" and by_name["mini/eyes"].hardware_id == "GoldeloxEyes"
    assert by_name["mini/servos"].message == "ok"


# -- ROS4HRI ---------------------------------------------------------------------------------------
def test_engagement_follows_the_users_position() -> None:
    levels = {p: hri.persons(p, "ana", ["ana"])[2] for p in UserPosition}
    assert levels[UserPosition.ABSENT] == {}  # nobody tracked
    assert levels[UserPosition.FAR] == {"ana": hri.DISENGAGED}
    assert levels[UserPosition.SITTING] == {"ana": hri.ENGAGING}
    assert levels[UserPosition.NEAR] == {"ana": hri.ENGAGED}
    assert levels[UserPosition.STANDING_UP] == {"ana": hri.DISENGAGING}


def test_the_unidentified_user_is_anonymous_and_never_known() -> None:
    tracked, known, levels = hri.persons(UserPosition.NEAR, "default", ["default", "ana", "bo b", "7x"])
    assert tracked == ["anonymous_person"] and levels == {"anonymous_person": hri.ENGAGED}
    assert known == ["ana", "bo_b", "p7x"]


@given(st.text(min_size=1, max_size=40))
def test_a_person_id_is_always_a_ros_name_token(user: str) -> None:
    pid = hri.person_id(user)
    assert pid and all(c.isascii() and (c.isalnum() or c == "_") for c in pid) and not pid[0].isdigit()


def test_faces_keep_their_id_while_they_overlap_and_are_dropped_after_keep_s() -> None:
    tracker = hri.HriTracker(keep_s=1.0)
    tracker.update(0.0, [[100, 100, 50, 50]], body=True)
    tracker.update(0.1, [[105, 102, 50, 50], [400, 100, 40, 40]], body=True)
    assert tracker.face_ids() == ["face1", "face2"] and tracker.body == "body1"
    tracker.update(0.5, [[402, 101, 40, 40]], body=False)
    assert [f.id for f in tracker.current_faces(0.5)] == ["face2"]
    tracker.update(1.2, [[403, 101, 40, 40]], body=False)  # face1 unseen for 1.1 s: gone
    assert tracker.face_ids() == ["face2"] and tracker.body is None
    tracker.update(1.3, [[100, 100, 50, 50]], body=True)
    assert tracker.face_ids() == ["face2", "face3"] and tracker.body == "body2"  # ids are never reused


def test_hri_messages_decode() -> None:
    ids = roundtrip(hri.ids_list(TYPES.types, 2.0, ["face1", "face2"]))
    roi = roundtrip(hri.roi(TYPES.types, 2.0, (320, 180, 640, 360), 1280, 720))
    level = roundtrip(hri.engagement(TYPES.types, 2.0, hri.ENGAGED))
    assert ids.ids == ["face1", "face2"]
    assert (roi.xmin, roi.ymin, roi.xmax, roi.ymax) == pytest.approx((0.25, 0.25, 0.75, 0.75))
    assert level.level == 3


def test_the_dms_state_carries_every_field_of_the_telemetry_state() -> None:
    from dms.records import Tick
    from dms.ros2.messages import dms_state
    from dms.telemetry.topics import state_message

    tick = Tick(42.0, "exploration_1", (3.0, 7.5), (0.0, 9.5), "relax", UserPosition.SITTING, "sleep", 81.25)
    state = state_message(tick, ("interaction", "rest"), ("social", "relax"), "ana")
    msg = roundtrip(dms_state(TYPES.types, 42.0, state))
    assert (msg.t_s, msg.phase, msg.user_id, msg.dominant, msg.user_position, msg.action) == (
        42.0, "exploration_1", "ana", "relax", "sitting", "sleep")
    assert msg.drive_names == ["interaction", "rest"] and list(msg.drives) == [3.0, 7.5]
    assert msg.motivation_names == ["social", "relax"] and list(msg.motivations) == [0.0, 9.5]
    assert msg.wellbeing_pct == 81.25 and msg.header.stamp.sec == 42
    idle = roundtrip(dms_state(TYPES.types, 1.0, {**state, "dominant": None, "action": None}))
    assert (idle.dominant, idle.action) == ("", "")
