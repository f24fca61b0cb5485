"""Where a simulation's user position comes from: the simulated world, read or rendered.

- ``oracle``: reads the simulated world's :class:`~hal_fakes.world.scene.SceneState` directly and
  maps it to a :class:`~dms.user_position.Detection` the way the paper's detector would see it
  (section 5: a seated user within the camera's 1.5 m depth range is *near*; a user in the room
  otherwise is *far*; nobody is *none*), then feeds a :class:`PositionTracker`. Fast: simulations
  of hours run in seconds.
- ``camera``: the real detector (:class:`dms.perception.UserDetector`) on the fake robot's camera,
  whose frames are rendered from the same scene (:func:`dms.simulation.perception.camera_source`).

:func:`make_simulated_source` is the only place that knows the kinds; the simulation, the
Gymnasium environment and ``mini sim`` all go through it. On the robot,
:func:`dms.sources.make_position_source` builds the camera source without any of this.
"""

from __future__ import annotations

from dms.perception import PerceptionParams
from dms.simulation.perception import camera_source
from dms.user_position import Detection, PositionTracker, UserPosition, UserPositionSource
from hal_fakes.world.scene import DEPTH_LIMIT_M, SceneProvider, SceneState
from mini_hw.clock import Clock
from mini_hw.robot import Robot

POSITION_SOURCE_KINDS: tuple[str, ...] = ("oracle", "camera")


def detection_from_scene(scene: SceneState, near_limit_m: float = DEPTH_LIMIT_M) -> Detection:
    """The raw detection a perfect detector makes of ``scene``."""
    if not scene.present:
        return Detection.NONE
    if scene.seated and scene.distance_m <= near_limit_m:
        return Detection.NEAR
    return Detection.FAR


class OracleSource:
    """A :class:`UserPositionSource` that reads the world's truth instead of camera frames."""

    def __init__(self, scene: SceneProvider, *, confirm_s: float = 10.0, near_limit_m: float = DEPTH_LIMIT_M) -> None:
        self.scene = scene
        self.tracker = PositionTracker(confirm_s=confirm_s)
        self.near_limit_m = near_limit_m
        self.detection = Detection.NONE

    def read_position(self, now: float) -> UserPosition:
        self.detection = detection_from_scene(self.scene.scene(now), self.near_limit_m)
        return self.tracker.update(self.detection, now)


def make_simulated_source(
    kind: str,
    robot: Robot,
    scene: SceneProvider,
    clock: Clock,
    *,
    confirm_s: float = 10.0,
    perception_params: PerceptionParams | None = None,
    frame_rate: float | None = None,
    seed: int = 0,
) -> UserPositionSource:
    """Build the position source called ``kind`` (one of :data:`POSITION_SOURCE_KINDS`) on ``scene``.

    ``frame_rate`` is how many frames per second of clock time the detector will really process
    (in a simulation that reads one frame per tick: ``1 / tick_s``); the frame-counted perception
    settings are adapted to it (:func:`dms.perception.params_for_frame_rate`). ``seed`` seeds the
    rendered sensor noise. ``confirm_s`` is the oracle tracker's confirmation delay.
    """
    if kind == "oracle":
        return OracleSource(scene, confirm_s=confirm_s)
    if kind == "camera":
        return camera_source(robot, scene, clock, perception_params, seed=seed, frame_rate=frame_rate)
    raise ValueError(f"unknown perception {kind!r} (known: {', '.join(POSITION_SOURCE_KINDS)})")
