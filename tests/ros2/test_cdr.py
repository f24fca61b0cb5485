"""mini_hw/ros2/cdr.py's hand-written CDR is rosbags' byte for byte: against rosbags' serialiser
with its own ROS 2 Jazzy definitions (not the shipped files), over generated sizes, encodings,
strings, stamps and values, and with each writer reused from one message to the next."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

rosbags_typesys = pytest.importorskip("rosbags.typesys", reason="pip install 'mini-hw[ros2]'")

from mini_hw.ros2.cdr import ImageCdr, JointStateCdr, StampedCdr, stamp_parts  # noqa: E402

JAZZY = rosbags_typesys.get_typestore(rosbags_typesys.Stores.ROS2_JAZZY)
T = JAZZY.types

texts = st.text(st.characters(exclude_categories=("Cs",), exclude_characters="\x00"), max_size=40)
secs = st.integers(0, 2**31 - 1)
nanosecs = st.integers(0, 999_999_999)
ENCODINGS = {"bgr8": (np.uint8, 3), "rgb8": (np.uint8, 3), "mono8": (np.uint8, 1), "16UC1": ("<u2", 1),
             "32FC1": ("<f4", 1), "mono16": ("<u2", 1)}  # fmt: skip


def rosbags_cdr(message: object, name: str) -> bytes:
    return bytes(JAZZY.serialize_cdr(message, name, little_endian=True))


def header(sec: int, nanosec: int, frame_id: str) -> object:
    return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec), frame_id=frame_id)


@settings(max_examples=150)
@given(st.lists(st.tuples(st.sampled_from(sorted(ENCODINGS)), st.integers(0, 9), st.integers(0, 9), secs, nanosecs,
                          texts, st.integers(0, 1), st.integers(0, 2**32 - 1)), min_size=1, max_size=4))  # fmt: skip
def test_images_are_rosbags_bytes_with_the_writer_reused(frames: list[tuple]) -> None:
    writer = ImageCdr()
    for encoding, height, width, sec, nanosec, frame_id, bigendian, seed in frames:
        dtype, channels = ENCODINGS[encoding]
        pixels = np.random.default_rng(seed).integers(0, 255, (height, width, channels), dtype=np.uint8)
        array = pixels.view(dtype) if np.dtype(dtype).itemsize == 1 else np.ascontiguousarray(
            np.repeat(pixels, np.dtype(dtype).itemsize, axis=2)).view(dtype)  # fmt: skip
        step = width * channels * np.dtype(dtype).itemsize
        ours = writer.write(sec, nanosec, frame_id, height, width, encoding, step, array, bigendian)
        message = T["sensor_msgs/msg/Image"](header=header(sec, nanosec, frame_id), height=height, width=width,
                                             encoding=encoding, is_bigendian=bigendian, step=step,
                                             data=array.reshape(-1).view(np.uint8))  # fmt: skip
        assert bytes(ours) == rosbags_cdr(message, "sensor_msgs/msg/Image")


@given(st.lists(texts, max_size=8, unique=True), texts, st.data())
def test_joint_states_are_rosbags_bytes_with_the_template_reused(
    names: list[str], frame_id: str, data: st.DataObject
) -> None:
    template = JointStateCdr(names, frame_id)
    for _ in range(3):
        sec, nanosec = data.draw(secs), data.draw(nanosecs)
        position = np.array(data.draw(st.lists(st.floats(width=64), min_size=len(names), max_size=len(names))),
                            dtype=np.float64)  # fmt: skip
        ours = template.write(sec, nanosec, position)
        empty = np.empty(0, dtype=np.float64)
        message = T["sensor_msgs/msg/JointState"](header=header(sec, nanosec, frame_id), name=names,
                                                  position=position, velocity=empty, effort=empty)  # fmt: skip
        assert bytes(ours) == rosbags_cdr(message, "sensor_msgs/msg/JointState")


def test_a_joint_state_of_other_length_is_refused() -> None:
    with pytest.raises(ValueError, match="2 joints but 3 positions"):
        JointStateCdr(["a", "b"]).write(0, 0, [1.0, 2.0, 3.0])


@given(secs, nanosecs, texts, st.integers(1, 4000), st.integers(1, 4000))
def test_a_restamped_camera_info_is_rosbags_bytes(
    sec: int, nanosec: int, frame_id: str, width: int, height: int
) -> None:
    def info(sec: int, nanosec: int) -> object:
        roi = T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
        return T["sensor_msgs/msg/CameraInfo"](
            header=header(sec, nanosec, frame_id), height=height, width=width, distortion_model="plumb_bob",
            d=np.zeros(5), k=np.arange(9.0), r=np.eye(3).reshape(-1), p=np.arange(12.0), binning_x=0, binning_y=0,
            roi=roi,
        )  # fmt: skip

    stamped = StampedCdr(rosbags_cdr(info(0, 0), "sensor_msgs/msg/CameraInfo"))
    assert bytes(stamped.write(sec, nanosec)) == rosbags_cdr(info(sec, nanosec), "sensor_msgs/msg/CameraInfo")


def test_only_little_endian_cdr_is_restamped() -> None:
    with pytest.raises(ValueError, match="little-endian CDR"):
        StampedCdr(b"\x00\x00\x00\x00" + bytes(12))


@given(st.floats(-1e3, 4e9, allow_nan=False))
def test_stamp_parts_are_the_nanoseconds_split(t: float) -> None:
    sec, nanosec = stamp_parts(t)
    assert 0 <= nanosec < 1_000_000_000 and sec * 1_000_000_000 + nanosec == max(0, round(t * 1e9))
