"""Scripted scenes for the perception tests: a timeline of scene states, and the truth for them."""

from __future__ import annotations

import bisect
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from dms.perception import PerceptionParams, UserDetector, params_for_frame_rate
from dms.simulation.perception import visible_detection
from dms.user_position import Detection, UserPosition
from hal_fakes import FakeCamera
from hal_fakes.camera import FakeCameraParams
from hal_fakes.world.render import RenderParams, SceneRenderer
from hal_fakes.world.scene import SceneState
from mini_hw.clock import SimulatedClock

StateAt = Callable[[float], SceneState]


@dataclass
class ScriptedScene:
    """A scene made of segments ``(start_s, state or fn(t) -> state)``, each until the next."""

    segments: list[tuple[float, SceneState | StateAt]] = field(default_factory=list)

    def at(self, start: float, state: SceneState | StateAt) -> ScriptedScene:
        if self.segments and start < self.segments[-1][0]:
            raise ValueError("segments must be in time order")
        self.segments.append((start, state))
        return self

    def walk(self, start: float, end: float, d0: float, d1: float) -> ScriptedScene:
        """A standing user walking from ``d0`` to ``d1`` metres between ``start`` and ``end``."""

        def state(t: float) -> SceneState:
            f = min(max((t - start) / (end - start), 0.0), 1.0)
            return SceneState.far(d0 + (d1 - d0) * f)

        return self.at(start, state)

    def scene(self, now: float) -> SceneState:
        starts = [s for s, _ in self.segments]
        i = max(bisect.bisect_right(starts, now) - 1, 0)
        state = self.segments[i][1]
        return state(now) if callable(state) else state

    def changes(self) -> list[float]:
        return [s for s, _ in self.segments]


STEADY = {Detection.NONE: UserPosition.ABSENT, Detection.FAR: UserPosition.FAR, Detection.NEAR: UserPosition.NEAR}


@dataclass
class Run:
    times: list[float]
    positions: list[UserPosition]
    truths: list[UserPosition]
    detector: UserDetector
    counted: list[bool]

    def agreement(self) -> float:
        pairs = [(p, t) for p, t, c in zip(self.positions, self.truths, self.counted, strict=True) if c]
        assert pairs, "no frame was counted"
        return sum(p == t for p, t in pairs) / len(pairs)

    def disagreements(self) -> list[tuple[float, UserPosition, UserPosition]]:
        return [
            (t, p, q)
            for t, p, q, c in zip(self.times, self.positions, self.truths, self.counted, strict=True)
            if c and p != q
        ]


def run_scene(
    scene: ScriptedScene,
    duration_s: float,
    *,
    fps: float = 30.0,
    seed: int = 0,
    render: RenderParams | None = None,
    params: PerceptionParams | None = None,
    settle_s: float | None = None,
    between_frames: Callable[[int, FakeCamera, SimulatedClock], None] | None = None,
    transitions: Sequence[tuple[float, float]] = (),
) -> Run:
    """Run the detector on the rendered scene for ``duration_s`` simulated seconds.

    ``params`` are used as given; without them, the defaults adapted to ``fps``.

    A frame counts for agreement unless it lies within ``settle_s`` after a scene change (default:
    the confirmation delay plus twice the window's duration plus 1 s) or inside one of the
    ``transitions`` intervals (a user walking, whose truth is ambiguous).
    """
    clock = SimulatedClock()
    camera = FakeCamera(FakeCameraParams(fps=fps), clock=clock)
    renderer = SceneRenderer(scene, info=camera.info, seed=seed, params=render)
    camera.set_frame_source(renderer)
    camera.open()
    p = params if params is not None else params_for_frame_rate(PerceptionParams(), fps)
    detector = UserDetector(camera, p, clock=clock)
    settle = settle_s if settle_s is not None else p.confirm_s + 2 * p.fusion.window / fps + 1.0
    changes = scene.changes()
    times: list[float] = []
    positions: list[UserPosition] = []
    truths: list[UserPosition] = []
    counted: list[bool] = []
    frame = 0
    while clock.now() < duration_s:
        if between_frames is not None:
            between_frames(frame, camera, clock)
        detector.step()
        now = clock.now()
        positions.append(detector.update_position(now))
        state = scene.scene(now)
        truths.append(STEADY[visible_detection(renderer, state, p)])
        times.append(now)
        recent = any(0 <= now - c < settle for c in changes)
        moving = any(a <= now <= b + settle for a, b in transitions)
        counted.append(not recent and not moving)
        frame += 1
    camera.close()
    return Run(times, positions, truths, detector, counted)
