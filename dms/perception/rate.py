"""The detector's frame-counted settings at another frame rate than the paper's 30 fps.

The detector's windows count frames, and the paper's values assume the DS325's 30 fps: a 15-frame
fusion window is 0.5 s, the movement mask's 150 frames are 5 s. A detector that processes another
number of frames per second (a simulation reading one frame per 1 s tick, a camera run at 15 fps)
gets its settings adapted by :func:`params_for_frame_rate`; ``docs/perception.md`` says what that
changes and costs.
"""

from __future__ import annotations

import dataclasses

from dms.perception.params import PerceptionParams

PAPER_FPS = 30.0
"""The rate the paper's frame counts refer to (the DS325's)."""


def params_for_frame_rate(
    params: PerceptionParams | None, fps: float, *, keep_window_time: bool = False
) -> PerceptionParams:
    """``params`` adapted to a detector that processes ``fps`` frames per second.

    The movement mask's life (``mask_max`` frames) is scaled to last as long in seconds as at
    30 fps (at least 2 frames, so a point survives the frame after it moved). The fusion window
    keeps its 15 frames by default, as the paper's vote does, which makes it ``15 / fps`` seconds
    long (15 s at 1 fps: a change is reported about 2/3 of that, 10 s, after it happens); with
    ``keep_window_time=True`` it is shrunk to keep 0.5 s (at least 3 frames; at 1 fps that is a
    3-frame vote over 3 s).
    """
    if not fps > 0:
        raise ValueError(f"fps must be > 0, got {fps}")
    p = params or PerceptionParams()
    ratio = fps / PAPER_FPS
    movement = dataclasses.replace(p.movement, mask_max=max(2, round(p.movement.mask_max * ratio)))
    fusion = p.fusion
    if keep_window_time:
        fusion = dataclasses.replace(p.fusion, window=max(3, round(p.fusion.window * ratio)))
    return dataclasses.replace(p, movement=movement, fusion=fusion)
