"""The face search's savings: per-frame CPU and recall, full search against ROI reuse and the gates, same run.

Run by hand from the repository's root (not part of the test suite)::

    python -m benchmarks.bench_face_roi            # the walk-in scenario at 10 and 30 fps
    python -m benchmarks.bench_face_roi --quick    # 10 fps only

Every configuration sees the same rendered frames (a seeded renderer on a simulated clock): the
"full" one searches the whole band every frame (``[perception.face] track_margin = 0``,
``change_gate = 0``, ``body_gate = false``: the behaviour before ROI reuse), "ROI reuse" adds ROI
reuse only, searching every face size in the ROI (the behaviour before the gates and
``track_scale``), "defaults" adds ``track_scale``, the change gate and the body gate
(``--gates`` adds the change gate alone, and with the body gate, at other thresholds). For each
it reports the detector's CPU per frame (``time.thread_time`` inside ``UserDetector.process``,
one OpenCV thread), the share of frames searched in full and not searched (gated), the per-frame
face recall (frames whose rendered face, at least the smallest findable size, has a detected box
centred on it, over such frames), the precision (detected boxes centred on the rendered face over
all boxes), and the tracked position's agreement with the truth outside the walks (as
``tests/perception/test_detector.py`` counts it).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import time

import cv2

from dms.perception import FaceParams, PerceptionParams, UserDetector, params_for_frame_rate
from tests.perception.scenes import run_scene
from tests.perception.test_detector import walk_in_and_out


def measure(fps: float, face: FaceParams, label: str) -> str:
    scene, walks = walk_in_and_out()
    costs: list[float] = []
    hits = truths = boxes_on = boxes_all = 0
    process = UserDetector.process

    def timed(self: UserDetector, frame):  # type: ignore[no-untyped-def]
        nonlocal hits, truths, boxes_on, boxes_all
        t0 = time.thread_time()
        try:
            return process(self, frame)
        finally:
            costs.append(time.thread_time() - t0)
            renderer = self.camera._source  # type: ignore[attr-defined]
            truth = renderer.face_box(scene.scene(frame.timestamp))
            faces = self.last_faces
            on = 0
            if truth is not None:
                cx = truth[0] + truth[2] / 2
                on = sum(abs(b[0] + b[2] / 2 - cx) < truth[2] / 2 for b in faces)
                if truth[2] >= self.face.min_detectable_px:
                    truths += 1
                    hits += on > 0
            boxes_on += on
            boxes_all += len(faces)

    params = dataclasses.replace(params_for_frame_rate(PerceptionParams(), fps), face=face)
    UserDetector.process = timed  # type: ignore[method-assign]
    try:
        run = run_scene(scene, 120, fps=fps, params=params, transitions=walks)
    finally:
        UserDetector.process = process  # type: ignore[method-assign]
    f = run.detector.face
    frames = max(f.full_searches + f.roi_searches + f.gated_frames + f.held_frames, 1)
    full_share, gated_share, held_share = f.full_searches / frames, f.gated_frames / frames, f.held_frames / frames
    p95 = statistics.quantiles(costs, n=20)[-1]
    return (f"| {fps:.0f} fps | {label} | {1000 * statistics.fmean(costs):.2f} / {1000 * p95:.2f} | "
            f"{100 * full_share:.0f} % | {100 * gated_share:.0f} % | {100 * held_share:.0f} % | "
            f"{hits}/{truths} = {hits / max(truths, 1):.1%} | "
            f"{boxes_on}/{boxes_all} = {boxes_on / max(boxes_all, 1):.1%} | {run.agreement():.2%} |")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="10 fps only")
    ap.add_argument("--fps", type=float, nargs="+", help="scene rates (default 10 and 30; --quick: 10)")
    ap.add_argument("--gates", type=float, nargs="+", default=[],
                    help="also run the change gate at these thresholds (grey levels)")  # fmt: skip
    args = ap.parse_args()
    cv2.setNumThreads(1)
    print(f"before: load average {os.getloadavg()[0]:.2f}, {os.cpu_count()} cores; OpenCV {cv2.__version__}")
    print("\n| scene rate | face search | detector CPU ms/frame mean / p95 | frames searched in full "
          "| frames not searched (gated) | held (tracked face, band unchanged) | face recall per frame | precision "
          "| position agreement |")  # fmt: skip
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    configs = [
        (FaceParams(track_margin=0.0, change_gate=0.0, body_gate=False), "full every frame"),
        (FaceParams(change_gate=0.0, body_gate=False, track_scale=0.0), "ROI reuse, every size"),
        (FaceParams(hold_unchanged=False), "ROI reuse of the face's size + change gate + body gate (before the hold)"),
        (FaceParams(), "defaults: the same + the hold"),
    ]
    configs += [(FaceParams(change_gate=g, body_gate=False), f"ROI reuse + change gate {g:g}") for g in args.gates]
    configs += [(FaceParams(change_gate=g), f"ROI reuse + change gate {g:g} + body gate") for g in args.gates]
    for fps in args.fps or ((10.0,) if args.quick else (10.0, 30.0)):
        for face, label in configs:
            print(measure(fps, face, label), flush=True)
    print(f"\nafter: load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
