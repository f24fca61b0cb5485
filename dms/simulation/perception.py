"""The detector in the simulated world: a fake camera rendering the scene, and a detector on it.

``mini sim paper --perception camera`` uses :func:`camera_source` instead of the fast "oracle"
source: the fake robot's camera renders what a DS325 would see of the simulated user
(:class:`hal_fakes.world.render.SceneRenderer`), and a :class:`UserDetector` reads it.

Frame rate. The detector's windows count frames, and the paper's values assume 30 fps: a
15-frame fusion window is 0.5 s, the movement mask's 150 frames are 5 s. The decision loop
calls :meth:`UserDetector.read_position` once per tick and each call processes
``frames_per_read`` frames, so in a simulation the detector runs at ``frames_per_read / tick_s``
frames per simulated second (1 fps for the paper's 1 s tick). :func:`params_for_frame_rate` adapts
the parameters to that rate; see ``docs/perception.md`` for what it changes and costs.
"""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING, Any

from dms.perception.detector import UserDetector
from dms.perception.face import FaceDetector
from dms.perception.params import FaceParams, PerceptionParams
from dms.perception.rate import params_for_frame_rate
from dms.user_position import Detection
from mini_hw.clock import Clock

if TYPE_CHECKING:
    from hal_fakes.world.render import RenderParams, SceneRenderer
    from hal_fakes.world.scene import SceneProvider, SceneState


def camera_source(
    robot: Any,
    scene: SceneProvider,
    clock: Clock | None = None,
    params: PerceptionParams | None = None,
    *,
    seed: int = 0,
    frame_rate: float | None = None,
    render: RenderParams | None = None,
    keep_window_time: bool = False,
) -> UserDetector:
    """Make ``robot.camera`` (a :class:`~hal_fakes.FakeCamera`) render ``scene`` and return a
    :class:`UserDetector` on it, a :class:`~dms.user_position.UserPositionSource` for the loop.

    ``frame_rate`` is the rate at which the detector will actually process frames, in frames per
    simulated second (``frames_per_read / tick_s`` of the loop); when given, the parameters are
    adapted with :func:`params_for_frame_rate`. ``seed`` seeds the sensor noise. The camera is not
    opened here (the robot opens its devices). Raises :class:`TypeError` when the camera is not a
    fake: a real camera sees the real world, never a rendered one.
    """
    p = params or PerceptionParams()
    if frame_rate is not None:
        p = params_for_frame_rate(p, frame_rate, keep_window_time=keep_window_time)
    render_scene(robot.camera, scene, seed=seed, params=render)
    return UserDetector(robot.camera, p, clock=clock if clock is not None else robot.clock)


def render_scene(camera: Any, scene: SceneProvider, *, seed: int = 0, params: RenderParams | None = None) -> None:
    """Make ``camera`` (a :class:`~hal_fakes.FakeCamera`) render every following frame from ``scene``.

    Raises :class:`TypeError` when the camera is not a fake: a real camera sees the real world,
    never a rendered one.
    """
    from hal_fakes.world.render import SceneRenderer

    set_source = getattr(camera, "set_frame_source", None)
    if set_source is None:
        raise TypeError(f"a simulated user needs a fake camera that takes a frame source; the robot's camera is "
                        f"{type(camera).__name__}")  # fmt: skip
    set_source(SceneRenderer(scene, info=camera.info, seed=seed, params=params))


def visible_detection(renderer: SceneRenderer, state: SceneState, params: PerceptionParams | None = None) -> Detection:
    """What a correct detector reports, once its windows have filled, for ``state`` drawn by
    ``renderer``: ``NEAR`` when the torso is within the depth range and at least ``min_width_px``
    of it in the view, else ``FAR`` when a face at least
    :attr:`FaceDetector.min_detectable_px` wide is in view, else ``NONE``.

    The tests compare the detector with it; a simulation's fast "oracle" source can use it to see
    exactly what the camera path can see (same boundaries, no detector cost).
    """
    if not state.present:
        return Detection.NONE
    p = params or PerceptionParams()
    if renderer.torso_in_depth(state):
        left, right = renderer.torso_columns(state)
        visible = min(right, renderer.info.depth_size[0]) - max(left, 0.0)
        if visible >= p.torso.min_width_px:
            return Detection.NEAR
    box = renderer.face_box(state)
    face = p.face
    if box is not None and box[2] >= _min_face_px(face):
        return Detection.FAR
    return Detection.NONE


@functools.lru_cache(maxsize=16)
def _min_face_px(face: FaceParams) -> int:
    return FaceDetector(face).min_detectable_px
