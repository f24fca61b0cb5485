"""What ``mini run`` costs: frames processed per camera frame, CPU seconds per wall second.

Runs the shipped entry point itself, ``mini_hw.cli.main(["run", ...])``, in this process for
``--seconds`` of wall time (real clock, a 30 fps camera), once without telemetry and once with
``--record`` (the MCAP recording of every channel), and reports for each run:

- the camera frames the detector processed (``UserDetector.process`` calls) per wall second, and
  that as a share of the camera's rate;
- this process's CPU seconds per wall second (``resource.getrusage(RUSAGE_SELF)``, user + system:
  every thread of the service, the drivers' and the telemetry writer's included; the emulators
  are other processes and are not counted), as a percentage of one core, over the steady state:
  from 2 s after the first processed frame to the last second before the run's end (the robot's
  opening and closing are left out; the whole call's figure is beside it);
- the CPU per frame of the camera's read (the DS325 driver: V4L2 calls, YUYV decode, depth
  unpacking) and of the detector (CPU time of the calling thread inside ``UserDetector.step`` and
  ``process``; OpenCV runs on that thread with ``[perception] opencv_threads = 1``), the rest of
  the service's CPU per wall second (the DMS ticks, the drivers' threads, the telemetry writer),
  and what the whole is at the camera's 30 fps: rest + 30 x (read + detector). On a loaded
  machine the process gets fewer frames than the camera gives; that last column is then the
  figure to compare with the 25 % budget (per-second costs that grow with the frame rate, such
  as the telemetry writer's, are counted at the measured rate);
- how the face search went: frames searched in full, in a ROI, not searched (gated);
- the load average of the machine over the run (the machine may be shared: CPU seconds are the
  fair figure, frame rates are the machine's).

``--emulated`` starts the whole emulated robot (``hal_fakes.emulators.robot``, each emulator its
own process) with the user ``--user`` (away, room, seated) in front of the DS325 emulator; the
robot's DS325 driver then reads the emulator's 1280x720 YUYV colour and 320x240 depth at 30 fps.
``--config FILE`` runs another robot. ``--repeat N`` runs everything N times (give the range).
``--compare`` runs each also as before the face search's gates (``BEFORE`` appended to the file),
one after the other on the same robot, so that before and after are measured in the same run.

    python benchmarks/bench_runtime.py --seconds 20
    python benchmarks/bench_runtime.py --seconds 20 --emulated --user away seated room --repeat 2 --compare
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import sys
import tempfile
import threading
import time
from collections.abc import Sequence
from pathlib import Path

from dms.perception import UserDetector
from mini_hw.cli import main as mini

SETTLE_S = 2.0
"""Seconds after the first processed frame before the steady-state window opens."""


def load() -> str:
    one, five, _ = os.getloadavg()
    return f"load average {one:.2f} (1 min), {five:.2f} (5 min), {os.cpu_count()} cores"


def cpu_s() -> float:
    """This process's CPU seconds so far, user + system, every thread."""
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def measure(seconds: float, config: str | None, record: bool, fps: float, label: str) -> str:
    costs: list[float] = []
    """CPU of each ``UserDetector.process`` call (the detector on one frame)."""
    steps = [0.0]
    """CPU of every ``UserDetector.step`` so far (the camera's read and the detector)."""
    detectors: list[UserDetector] = []
    process, step = UserDetector.process, UserDetector.step

    def timed_process(self: UserDetector, frame):  # type: ignore[no-untyped-def]
        if not detectors:
            detectors.append(self)
        t0 = time.thread_time()
        try:
            return process(self, frame)
        finally:
            costs.append(time.thread_time() - t0)

    def timed_step(self: UserDetector):  # type: ignore[no-untyped-def]
        t0 = time.thread_time()
        try:
            return step(self)
        finally:
            steps[0] += time.thread_time() - t0

    samples: list[tuple[float, float, int, float]] = []
    """(wall, CPU, frames, CPU of the steps) every 0.25 s while the run lasts."""
    done = threading.Event()

    def sample() -> None:
        while not done.wait(0.25):
            samples.append((time.monotonic(), cpu_s(), len(costs), steps[0]))

    UserDetector.process = timed_process  # type: ignore[method-assign]
    UserDetector.step = timed_step  # type: ignore[method-assign]
    sampler = threading.Thread(target=sample, name="bench-sampler", daemon=True)
    loads: list[float] = []
    try:
        with tempfile.TemporaryDirectory() as tmp:
            args = ["run", "--duration", str(seconds), "--db", str(Path(tmp) / "l.sqlite"), "--seed", "1",
                    "--log-level", "error"]  # fmt: skip
            if config:
                args += ["--config", config]
            if record:
                args += ["--record", str(Path(tmp) / "run.mcap")]
            loads.append(os.getloadavg()[0])
            sampler.start()
            wall0, cpu0 = time.monotonic(), cpu_s()
            rc = mini(args)
            wall, cpu = time.monotonic() - wall0, cpu_s() - cpu0
            done.set()
            sampler.join()
            loads.append(os.getloadavg()[0])
            size = (Path(tmp) / "run.mcap").stat().st_size if record else 0
    finally:
        UserDetector.process, UserDetector.step = process, step  # type: ignore[method-assign]
    run = f"--record ({size / 1e6:.1f} MB)" if record else "no telemetry"
    if rc != 0:
        return f"| {label} | {run} | mini run exited {rc} | | | | | | |"
    steady = _steady(samples)
    if steady is None:
        return f"| {label} | {run} | {len(costs)} frames: too few to find a steady state | | | | | | |"
    s_wall, s_cpu, s_frames, s_steps = steady
    rate = s_frames / s_wall
    mean_ms = 1000 * statistics.fmean(costs) if costs else float("nan")
    p95_ms = 1000 * statistics.quantiles(costs, n=20)[-1] if len(costs) >= 20 else float("nan")
    step_ms = 1000 * s_steps / max(s_frames, 1)
    rest_pct = 100 * (s_cpu - s_steps) / s_wall
    at_fps = rest_pct + step_ms / 10 * fps  # ms per frame x frames per second = ms per s, in % of 1000 ms
    face = detectors[0].face if detectors else None
    search = "-"
    if face is not None:
        n = max(face.full_searches + face.roi_searches + face.gated_frames + face.held_frames, 1)
        search = (f"{100 * face.full_searches / n:.0f} / {100 * face.roi_searches / n:.0f} / "
                  f"{100 * face.gated_frames / n:.0f} / {100 * face.held_frames / n:.0f} %")  # fmt: skip
    return (f"| {label} | {run} | {s_frames} in {s_wall:.1f} s: {rate:.1f}/s ({100 * rate / fps:.0f} %) | "
            f"{100 * s_cpu / s_wall:.1f} % (whole call {100 * cpu / wall:.1f} %) | "
            f"{step_ms - mean_ms:.2f} + {mean_ms:.2f} (p95 {p95_ms:.2f}) | {rest_pct:.1f} % | **{at_fps:.1f} %** | "
            f"{search} | {loads[0]:.1f} -> {loads[1]:.1f} |")  # fmt: skip


def _steady(samples: Sequence[tuple[float, float, int, float]]) -> tuple[float, float, int, float] | None:
    """(wall s, CPU s, frames, steps' CPU s) between 2 s after the first frame and the last
    sample but 4 (the closing robot is left out)."""
    first = next((s for s in samples if s[2] > 0), None)
    if first is None:
        return None
    start = next((s for s in samples if s[0] >= first[0] + SETTLE_S), None)
    end = samples[-5] if len(samples) > 5 else None
    if start is None or end is None or end[0] - start[0] < 1.0:
        return None
    return end[0] - start[0], end[1] - start[1], end[2] - start[2], end[3] - start[3]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0, help="wall seconds of each run (default 20)")
    ap.add_argument("--config", metavar="FILE", help="robot config (default: every device a fake)")
    ap.add_argument("--fps", type=float, default=30.0, help="the camera's rate, for the share (default 30)")
    ap.add_argument("--repeat", type=int, default=1, help="run everything this many times (default 1)")
    ap.add_argument("--record-only", action="store_true", help="only the runs with --record")
    ap.add_argument("--compare", action="store_true",
                    help="with a robot file: also run the detector as before the gates, in the same run")  # fmt: skip
    ap.add_argument("--emulated", action="store_true",
                    help="start the whole emulated robot (hal_fakes.emulators.robot) and run on it")  # fmt: skip
    ap.add_argument("--user", nargs="+", default=["away"], choices=["away", "room", "seated"],
                    help="--emulated: where the user is, one robot each (default away)")  # fmt: skip
    args = ap.parse_args()
    print(f"before: {load()}")
    what = "the emulated robot (every device a real driver on its emulator)" if args.emulated else (
        f"--config {args.config}" if args.config else "the default fakes")  # fmt: skip
    print(f"\n### mini run on {what}, {args.seconds:.0f} s of wall time each\n")
    print(
        "| scene | run | frames processed (steady state) | CPU / wall measured, one core = 100 % "
        "| CPU ms per frame: camera read + detector | rest of the service, CPU / wall | at 30 fps "
        "| face search full / ROI / gated / held | load 1 min |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for _ in range(args.repeat):
        for user in args.user if args.emulated else ["-"]:
            if args.emulated:
                _emulated(args, user)
            else:
                _runs(args, args.config, "fakes" if not args.config else Path(args.config).name)
    print(f"\nafter: {load()}")
    return 0


def _emulated(args: argparse.Namespace, user: str) -> None:
    from hal_fakes.emulators.robot import EmulatedRobot

    with tempfile.TemporaryDirectory() as tmp:
        robot = EmulatedRobot(Path(tmp) / "robot")
        robot.user_place = user
        robot.start()
        try:
            _runs(args, str(robot.config_path), f"emulated, user {user}")
        finally:
            robot.stop()


BEFORE = """
[perception]
opencv_threads = 0

[perception.face]
change_gate = 0.0
body_gate = false
track_scale = 0.0
"""
"""What ``--compare`` appends to the robot's file: the detector before the gates (every face-less
frame searched), before ``track_scale`` (every size searched in the ROI) and before
``opencv_threads = 1`` (OpenCV's pool of one thread per core)."""


def _runs(args: argparse.Namespace, config: str | None, label: str) -> None:
    configs = [(config, label)]
    if args.compare and config:
        before = Path(config).with_name("before-" + Path(config).name)
        before.write_text(Path(config).read_text(encoding="utf-8") + BEFORE, encoding="utf-8")
        configs = [(str(before), f"{label}, before (no gates, every ROI size, OpenCV pool)")]
        configs.append((config, f"{label}, after"))
    for record in (True,) if args.record_only else (False, True):
        for path, name in configs:
            print(measure(args.seconds, path, record, args.fps, name), flush=True)


if __name__ == "__main__":
    sys.exit(main())
