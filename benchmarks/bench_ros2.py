"""ROS 2 benchmark: what ``mini ros2`` costs and how fast a ROS command reaches a device, beside
``mini serve``'s own key space in the same run.

Run by hand (not a test)::

    python benchmarks/bench_ros2.py [--seconds 20] [--samples 300] [--cpu-only]

- **CPU**: ``mini ros2`` on the robot of fakes as its own process (``--joint-rate 100
  --camera-fps 15``), its CPU seconds (``/proc/<pid>/stat`` utime + stime) over ``--seconds``
  while a zenoh-ros2-sdk node in this process subscribes to ``/joint_states`` and
  ``/camera/color/image_raw``, next to the same process with nobody subscribed; the rates the
  peer received. The target (issue 21): <= 10 % of one core for both together. Beside them, before
  and after, the **baseline**: the same robot of fakes in a process of its own (this script with
  ``--camera-baseline S``) reading its camera at 15 fps as ``mini ros2``'s camera thread does, with
  nothing published: the camera's own cost (the fake renders each frame), which the robot pays
  whoever reads the camera. The streams' cost is the whole process's minus that baseline; the load
  average is printed beside every figure.
- **Latency**: from a peer's publish of ``/say`` (``std_msgs/String``) or ``/joint_goals``
  (``sensor_msgs/JointState``) to the device call (the speaker's ``say``, the servos' ``move``:
  the instant the HAL interface publishes its telemetry after the driver's hook), p50 / p99 / max;
  beside ``speaker.say`` and ``servos.move`` through the ``zenoh`` driver against ``mini serve``'s
  engine. Both robots run in this process on the fakes (one clock, ``CLOCK_MONOTONIC``), the
  peer / client in this process too, each over its own loopback Zenoh session.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from importlib import metadata
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from benchmarks.bench_zenoh import cpu_seconds, row  # noqa: E402
from mini_hw import telemetry  # noqa: E402
from tests.drivers.zenoh.served import free_port  # noqa: E402
from tests.ros2.peer import Peer  # noqa: E402
from tests.service.procs import MiniRun  # noqa: E402

CAMERA_FPS = 15


def load() -> str:
    return f"{os.getloadavg()[0]:.1f}"


def window(pid: int, seconds: float) -> tuple[float, float, str]:
    """CPU seconds of process ``pid`` over ``seconds`` of wall time: (cpu, wall, load average at its end)."""
    c0, w0 = cpu_seconds(pid), time.monotonic()
    time.sleep(seconds)
    return cpu_seconds(pid) - c0, time.monotonic() - w0, load()


def camera_baseline() -> int:
    """``--camera-baseline S``: the robot of fakes (the same ``Robot`` as ``mini ros2``'s), its camera
    read at 15 fps as ``mini ros2``'s camera thread reads it, nothing published (no Zenoh, no ROS)."""
    from mini_hw.clock import MonotonicClock
    from mini_hw.robot import Robot

    seconds = float(sys.argv[sys.argv.index("--camera-baseline") + 1])
    robot = Robot.from_config(None, clock=MonotonicClock())
    robot.open()
    clock, period, frames = robot.clock, 1.0 / CAMERA_FPS, 0
    try:
        print("reading", flush=True)
        end = clock.now() + seconds
        while clock.now() < end:
            frame = robot.camera.read(timeout=1.0)
            frames += 1
            clock.sleep(max(0.0, frame.timestamp + period + 0.001 - clock.now()))
    finally:
        robot.close()
    print(f"frames {frames}", flush=True)
    return 0


def baseline_row(seconds: float) -> float:
    proc = subprocess.Popen([sys.executable, __file__, "--camera-baseline", str(seconds + 4.0)], stdout=subprocess.PIPE,
                            text=True)  # fmt: skip
    try:
        assert proc.stdout is not None and proc.stdout.readline().strip() == "reading"
        time.sleep(2.0)
        cpu, wall, at = window(proc.pid, seconds)
        proc.wait(timeout=30)
        frames = int(proc.stdout.read().split()[-1])
    finally:
        proc.kill()
    pct = cpu / wall * 100
    print(f"| baseline: the robot of fakes, camera read at {CAMERA_FPS} fps ({frames / (seconds + 4.0):.1f} frames/s), "
          f"nothing published, no ROS | - | - | {cpu:.2f} | {pct:.1f} | {at} |")  # fmt: skip
    return pct


def bench_cpu(tmp: Path, seconds: float) -> None:
    from mini_hw.zenoh_session.secret import load_or_create_secret_file

    print(f"\n### `mini ros2 --joint-rate 100 --camera-fps {CAMERA_FPS}` CPU, robot of fakes, {seconds:.0f} s a row "
          f"(load average {load()} at the start)\n")  # fmt: skip
    print("| process, subscribed | /joint_states received /s | colour images received /s | CPU s | % of one core "
          "| load average |\n| --- | --- | --- | --- | --- | --- |")  # fmt: skip
    baselines = [baseline_row(seconds)]
    port, domain = free_port(), 77
    secret_file = tmp / "bench.secret"
    secret = load_or_create_secret_file(secret_file)
    run = MiniRun("--listen", f"tcp/127.0.0.1:{port}", "--secret-file", str(secret_file), "--domain", str(domain),
                  "--joint-rate", "100", "--camera-fps", str(CAMERA_FPS), command="ros2")  # fmt: skip
    both = 0.0
    try:
        run.wait_for(r"ros2: domain \d+ via", timeout=60)
        pid = run.proc.pid
        time.sleep(2.0)
        cpu, wall, at = window(pid, seconds)
        print(f"| mini ros2, nothing | 0 | 0 | {cpu:.2f} | {cpu / wall * 100:.1f} | {at} |")
        peer = Peer(port, secret, domain)
        try:
            image = ("/camera/color/image_raw", "sensor_msgs/msg/Image")
            phases = {"/joint_states (100 Hz)": [("/joint_states", "sensor_msgs/msg/JointState")],
                      f"/camera/color/image_raw ({CAMERA_FPS} fps)": [image]}  # fmt: skip
            phases["**both**"] = [topic for topics in phases.values() for topic in topics]
            for label, topics in phases.items():
                subs = [peer.subscribe(topic, msgtype) for topic, msgtype in topics]
                for sub in subs:
                    sub.wait(2, timeout=30)
                time.sleep(1.0)
                before = {t: len(sub.messages) for (t, _), sub in zip(topics, subs, strict=True)}
                cpu, wall, at = window(pid, seconds)
                rate = {t: (len(sub.messages) - before[t]) / wall for (t, _), sub in zip(topics, subs, strict=True)}
                joints, images = rate.get("/joint_states", 0.0), rate.get("/camera/color/image_raw", 0.0)
                both = cpu / wall * 100
                print(f"| mini ros2, {label} | {joints:.1f} | {images:.1f} | {cpu:.2f} | {both:.1f} | {at} |")
                peer.close()  # its subscriptions' tokens go: the robot stops publishing
                time.sleep(2.0)
                peer = Peer(port, secret, domain)
        finally:
            peer.close()
    finally:
        run.kill()
    baselines.append(baseline_row(seconds))
    base = sum(baselines) / len(baselines)
    print(f"\nBoth streams: the whole `mini ros2` process {both:.1f} % of one core; the camera's own cost "
          f"(baseline, mean of the two rows) {base:.1f} %; so the two ROS streams cost {both - base:.1f} % "
          f"(target <= 10 %: {'met' if both - base <= 10 else 'NOT met'}).")  # fmt: skip


class DeviceCalls:
    """The instants the HAL's speaker and servos were called (their telemetry), by text / goal."""

    def __init__(self) -> None:
        self.at: dict[Any, float] = {}
        self.arrived = threading.Condition()
        self._sub = telemetry.subscribe(self._on, ["/speaker/utterance", "/servos/state"])

    def _on(self, topic: telemetry.Topic, t: float, message: Any) -> None:
        key = message.get("say") if "say" in message else message.get("goal_deg", {}).get("head_pan")
        if isinstance(key, float):
            key = round(key, 1)  # radians and back: the goal in degrees to 1e-14
        if key is not None:
            with self.arrived:
                self.at[key] = time.monotonic()
                self.arrived.notify_all()

    def wait(self, key: Any, timeout: float = 5.0) -> float | None:
        with self.arrived:
            self.arrived.wait_for(lambda: key in self.at, timeout)
            return self.at.get(key)

    def close(self) -> None:
        self._sub.close()


def measure(calls: DeviceCalls, n: int, send: Callable[[int], Any], key: Callable[[int], Any]) -> list[float]:
    out = []
    for i in range(n):
        t0 = time.monotonic()
        send(i)
        t1 = calls.wait(key(i))
        if t1 is not None:
            out.append(t1 - t0)
        time.sleep(0.01)
    return out


def goal_deg(i: int) -> float:
    return round(-30.0 + (i % 600) * 0.1, 1)


def bench_latency(tmp: Path, n: int) -> None:

    from dms.ros2.cli import Link, ros_node
    from dms.ros2.node import NodeOptions
    from drivers.zenoh.link import ZenohParams
    from drivers.zenoh.outputs import ZenohServos, ZenohSpeaker
    from drivers.zenoh.server import RobotServer, ServeOptions
    from mini_hw.clock import MonotonicClock
    from mini_hw.robot import Robot
    from mini_hw.zenoh_session.secret import load_or_create_secret_file

    print(f"\n### Command -> device call, robot of fakes in this process (load average {os.getloadavg()[0]:.1f})\n")
    print("| path | n | p50 ms | p99 ms | max ms |\n| --- | --- | --- | --- | --- |")
    secret_file = tmp / "lat.secret"
    secret = load_or_create_secret_file(secret_file)
    calls = DeviceCalls()
    try:
        # ROS 2: a peer's publish -> the robot's main thread -> the device
        port, domain = free_port(), 78
        robot = Robot.from_config(None, clock=MonotonicClock())
        robot.open()
        stop = threading.Event()
        try:
            link = Link(f"tcp/127.0.0.1:{port}", None, None, secret)
            with ros_node(link, robot, NodeOptions(), domain) as node:
                def main_thread() -> None:  # what mini ros2's main thread does without --dms
                    while not stop.is_set():
                        node.serve_until(robot.clock.now() + 0.05)

                worker = threading.Thread(target=main_thread)
                worker.start()
                peer = Peer(port, secret, domain)
                try:
                    say = peer.publisher("/say", "std_msgs/msg/String")
                    goals = peer.publisher("/joint_goals", "sensor_msgs/msg/JointState")
                    time.sleep(1.0)  # the publishers' liveliness reaches the robot
                    row("ROS 2 `/say` publish -> `speaker.say`",
                        measure(calls, n, lambda i: say.publish(data=f"ros {i}"), lambda i: f"ros {i}"))

                    def goal(i: int) -> None:
                        goals.publish(header=peer.header(), name=["head_pan"], velocity=np.empty(0),
                                      position=np.array([math.radians(goal_deg(i))]), effort=np.empty(0))  # fmt: skip

                    row("ROS 2 `/joint_goals` publish -> `servos.move`", measure(calls, n, goal, goal_deg))
                finally:
                    peer.close()
                    stop.set()
                    worker.join()
        finally:
            robot.close()
        # mini serve's key space: the zenoh driver's call -> the device
        robot = Robot.from_config(None, clock=MonotonicClock())
        robot.open()
        endpoint = f"tcp/127.0.0.1:{free_port()}"
        server = RobotServer(robot, ServeOptions(robot="bench", listen=endpoint, secret=secret))
        server.start()
        try:
            params = ZenohParams(robot="bench", connect=endpoint, secret_file=str(secret_file), timeout_s=5.0,
                                 connect_timeout_s=15.0)  # fmt: skip
            with ZenohSpeaker(params, name="speaker") as speaker, ZenohServos(params, name="servos") as servos:
                row("mini serve `speaker.say` call -> `speaker.say`",
                    measure(calls, n, lambda i: speaker.say(f"serve {i}"), lambda i: f"serve {i}"))
                row("mini serve `servos.move` call -> `servos.move`",
                    measure(calls, n, lambda i: servos.move({"head_pan": goal_deg(i)}), goal_deg))
        finally:
            server.stop()
            robot.close()
    finally:
        calls.close()


def main() -> int:
    if "--camera-baseline" in sys.argv:
        return camera_baseline()
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--samples", type=int, default=300)
    ap.add_argument("--cpu-only", action="store_true", help="the CPU part only (no latency)")
    args = ap.parse_args()
    print(f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, python {platform.python_version()}, "
          f"{platform.machine()}, {os.cpu_count()} cores, eclipse-zenoh {metadata.version('eclipse-zenoh')}, "
          f"rosbags {metadata.version('rosbags')}, zenoh-ros2-sdk {metadata.version('zenoh-ros2-sdk')}, "
          f"load average {' '.join(f'{v:.1f}' for v in os.getloadavg())}")  # fmt: skip
    with tempfile.TemporaryDirectory(prefix="bench-ros2-") as tmp:
        bench_cpu(Path(tmp), args.seconds)
        if not args.cpu_only:
            bench_latency(Path(tmp), args.samples)
    return 0


if __name__ == "__main__":
    sys.exit(main())
