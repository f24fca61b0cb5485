"""The robot's HAL readings as ROS 2 messages, and ROS 2 commands as HAL arguments.

Pure functions: a reading in (servo angles, an :class:`~mini_hw.devices.camera.RGBDFrame`, every
device's :class:`~mini_hw.device.DeviceHealth`), a rosbags message object out, built from the
message classes of a rosbags type store (``types``: ``typestore.types``, the definitions shipped
in the package by :mod:`mini_hw.ros2`), which rosbags serialises to CDR. The two high-rate streams
are written as CDR directly instead (:mod:`mini_hw.ros2.cdr`: the same bytes, without rosbags'
fresh buffer per message): the images (:func:`color_image`, :func:`depth_image`) and the joint
states (:class:`JointStates`). Nothing here touches Zenoh, so every mapping is tested on its own
and every published topic decodes with rosbags.

Conventions (REP-103 / REP-104, what ``ros2 topic echo`` and rviz2 expect):

- angles in radians (the HAL speaks degrees), velocities in rad/s;
- header stamps are wall time (seconds since the epoch, as ROS expects): the caller turns the
  robot clock's reading of the moment (a frame's capture, a servo read) into it
  (:class:`dms.ros2.node.RobotNode`);
- colour ``bgr8`` (the HAL's order, no copy of the pixels), depth ``16UC1`` in millimetres as the
  HAL gives it after ``mini camera calibrate`` (0: no reading);
- ``camera_info`` is a pinhole model from the sensor's declared field of view (no distortion:
  the DS325's factory intrinsics are not read by the driver).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import numpy.typing as npt

from mini_hw.device import DeviceHealth
from mini_hw.ros2.cdr import ImageCdr, JointStateCdr, stamp_parts

Types = Mapping[str, Any]
"""Message classes by ROS type name (``typestore.types`` of a rosbags type store)."""

COLOR_FRAME = "camera_color_optical_frame"
DEPTH_FRAME = "camera_depth_optical_frame"


def stamp(types: Types, t: float) -> Any:
    """``builtin_interfaces/msg/Time`` of clock time ``t`` (seconds; negative times clamp to 0)."""
    sec, nanosec = stamp_parts(t)
    return types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)


def header(types: Types, t: float, frame_id: str = "") -> Any:
    return types["std_msgs/msg/Header"](stamp=stamp(types, t), frame_id=frame_id)


def boolean(types: Types, value: bool) -> Any:
    return types["std_msgs/msg/Bool"](data=bool(value))


def string(types: Types, text: str) -> Any:
    return types["std_msgs/msg/String"](data=str(text))


# -- servos ---------------------------------------------------------------------------------------
class JointStates:
    """``sensor_msgs/msg/JointState`` CDR of the servos' present angles (radians), in joint order:
    the template of :class:`~mini_hw.ros2.cdr.JointStateCdr` for the joints read, made again if
    they change (the 100 Hz stream is neither built as a message object nor walked by rosbags)."""

    def __init__(self) -> None:
        self._template: JointStateCdr | None = None

    def cdr(self, t: float, positions_deg: Mapping[str, float]) -> bytearray:
        """The CDR at clock time ``t`` (valid until the next call: publish it at once)."""
        template = self._template
        if template is None or template.names != tuple(positions_deg):
            template = self._template = JointStateCdr(list(positions_deg))
        degrees = np.fromiter(positions_deg.values(), dtype=np.float64, count=len(template.names))
        return template.write(*stamp_parts(t), np.radians(degrees))


def joint_goals(message: Any) -> tuple[dict[str, float], float | None]:
    """The HAL's ``move`` arguments of a goal ``sensor_msgs/msg/JointState``: target angles in
    degrees by joint, and the speed (deg/s) of the slowest given velocity, or None (the joints'
    own maximum). Raises ``ValueError`` naming what is wrong; the HAL checks limits and speeds."""
    names = list(message.name)
    position = np.asarray(message.position, dtype=np.float64)
    velocity = np.asarray(message.velocity, dtype=np.float64)
    if not names:
        raise ValueError("a joint goal names no joint")
    if len(position) != len(names):
        raise ValueError(f"a joint goal has {len(names)} names but {len(position)} positions")
    if len(set(names)) != len(names):
        raise ValueError(f"a joint goal names a joint twice: {', '.join(names)}")
    if len(velocity) not in (0, len(names)):
        raise ValueError(f"a joint goal has {len(names)} names but {len(velocity)} velocities")
    targets = {name: math.degrees(float(p)) for name, p in zip(names, position, strict=True)}
    speed = None
    if len(velocity):
        if not np.all(np.isfinite(velocity)) or not np.all(velocity > 0):
            raise ValueError(f"joint goal velocities must be finite and > 0 rad/s, got {velocity.tolist()}")
        speed = math.degrees(float(velocity.min()))
    return targets, speed


# -- camera ---------------------------------------------------------------------------------------
def color_image(writer: ImageCdr, t: float, color: npt.NDArray[np.uint8], frame_id: str = COLOR_FRAME) -> bytearray:
    """``sensor_msgs/msg/Image`` ``bgr8`` CDR of an (h, w, 3) uint8 BGR image, written by ``writer``
    (one copy of the pixels; valid until its next write)."""
    height, width = color.shape[:2]
    return writer.write(*stamp_parts(t), frame_id, height, width, "bgr8", width * 3, np.ascontiguousarray(color))


def depth_image(writer: ImageCdr, t: float, depth_mm: npt.NDArray[np.uint16], frame_id: str = DEPTH_FRAME) -> bytearray:
    """``sensor_msgs/msg/Image`` ``16UC1`` CDR (millimetres, little-endian) of an (h, w) uint16 depth map."""
    height, width = depth_mm.shape
    data = np.ascontiguousarray(depth_mm, dtype="<u2")
    return writer.write(*stamp_parts(t), frame_id, height, width, "16UC1", width * 2, data)


def camera_info(types: Types, t: float, size: tuple[int, int], fov_deg: tuple[float, float], frame_id: str) -> Any:
    """``sensor_msgs/msg/CameraInfo``: a pinhole model of a (width, height) sensor with the given
    horizontal and vertical field of view (degrees), the principal point at the centre."""
    width, height = size
    fx = (width / 2.0) / math.tan(math.radians(fov_deg[0]) / 2.0)
    fy = (height / 2.0) / math.tan(math.radians(fov_deg[1]) / 2.0)
    cx, cy = (width - 1) / 2.0, (height - 1) / 2.0
    k = np.array([fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0])
    r = np.array([1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0])
    p = np.array([fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0])
    roi = types["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
    return types["sensor_msgs/msg/CameraInfo"](
        header=header(types, t, frame_id), height=height, width=width, distortion_model="plumb_bob",
        d=np.zeros(5), k=k, r=r, p=p, binning_x=0, binning_y=0, roi=roi,
    )  # fmt: skip


# -- health ---------------------------------------------------------------------------------------
def diagnostics(types: Types, t: float, health: Mapping[str, DeviceHealth], drivers: Mapping[str, str]) -> Any:
    """``diagnostic_msgs/msg/DiagnosticArray``: one status per device (``mini/<kind>``), OK or
    ERROR with the device's own one-line detail, ``hardware_id`` its driver; an absent device
    (the config leaves it out) is STALE: it is not broken, the robot has none."""
    status_cls = types["diagnostic_msgs/msg/DiagnosticStatus"]
    key_value = types["diagnostic_msgs/msg/KeyValue"]
    statuses = []
    for kind, h in health.items():
        driver = drivers.get(kind, "")
        absent = not h.ok and h.detail.startswith("absent:")
        level = status_cls.OK if h.ok else status_cls.STALE if absent else status_cls.ERROR
        message = h.detail or ("ok" if h.ok else "failing")
        statuses.append(status_cls(level=level, name=f"mini/{kind}", message=message,
                                   hardware_id=driver, values=[key_value(key="driver", value=driver)]))  # fmt: skip
    return types["diagnostic_msgs/msg/DiagnosticArray"](header=header(types, t), status=statuses)


# -- the decision-making system -------------------------------------------------------------------
def dms_state(types: Types, t: float, state: Mapping[str, Any]) -> Any:
    """``mini_msgs/msg/DmsState`` of a ``/dms/state`` telemetry message
    (:func:`dms.telemetry.topics.state_message`): the drives and motivations as name/value pairs."""
    drives, motivations = state["drives"], state["motivations"]
    return types["mini_msgs/msg/DmsState"](
        header=header(types, t), t_s=float(state["t_s"]), phase=state["phase"], user_id=state["user_id"],
        drive_names=list(drives), drives=np.array(list(drives.values()), dtype=np.float64),
        motivation_names=list(motivations), motivations=np.array(list(motivations.values()), dtype=np.float64),
        dominant=state["dominant"] or "", user_position=state["user"], action=state["action"] or "",
        wellbeing_pct=float(state["wellbeing_pct"]),
    )  # fmt: skip
