"""User detection from Mini's RGB-D camera (paper, section 5).

- :class:`BodyDetector` (depth): :class:`MovementFilter` + :class:`TorsoDetector`;
- :class:`FaceDetector` (colour): Viola-Jones with OpenCV's Haar cascade;
- :class:`FusionWindow`: the 15-frame vote between body and face;
- :class:`UserDetector`: all of it on a :class:`~mini_hw.devices.camera.Camera`, with the
  :class:`~dms.user_position.PositionTracker`; it is a :class:`~dms.user_position.UserPositionSource`.
- :func:`params_for_frame_rate`: the frame-counted settings at the rate the detector really runs.

The detector on a fake camera rendering a simulated scene is the simulation's
(:mod:`dms.simulation.perception`).

Parameters: :class:`PerceptionParams`, the ``[perception]`` config table. See ``docs/perception.md``.
"""

from dms.perception.body import BodyDetector, MovementFilter, TorsoCandidates, TorsoDetector, change_matrix, grey_code
from dms.perception.detector import PerceptionStats, UserDetector
from dms.perception.face import Box, FaceDetector
from dms.perception.fusion import FusionWindow
from dms.perception.params import FaceParams, FusionParams, MovementParams, PerceptionParams, TorsoParams
from dms.perception.rate import PAPER_FPS, params_for_frame_rate
from dms.user_position import Detection, PositionTracker, UserPosition

__all__ = [
    "PAPER_FPS",
    "BodyDetector",
    "Box",
    "Detection",
    "FaceDetector",
    "FaceParams",
    "FusionParams",
    "FusionWindow",
    "MovementFilter",
    "MovementParams",
    "PerceptionParams",
    "PerceptionStats",
    "PositionTracker",
    "TorsoCandidates",
    "TorsoDetector",
    "TorsoParams",
    "UserDetector",
    "UserPosition",
    "change_matrix",
    "grey_code",
    "params_for_frame_rate",
]
