"""Head-of-line blocking: do small ROS 2 messages get dropped behind a congested image stream?

Run by hand (not a test)::

    python benchmarks/bench_ros2_priority.py [--rounds 3] [--messages 200] [--hogs 4]

A :class:`mini_hw.ros2.node.Node` publishes 2.7 MB ``sensor_msgs/Image`` samples (1280x720 BGR,
the DS325's colour frame) at 30 per second and, meanwhile, a small ``std_msgs/String`` every 50 ms
(as ``/commands/refused`` or a touch event would come) over loopback to a second Zenoh session. That
subscriber takes 0.2 s of CPU per image (a viewer decoding it on a starved machine), so the link
backs up. Both publishers use rmw_zenoh's default QoS (reliable, keep last: congestion control
``DROP``), so Zenoh drops what it cannot queue. Each round runs twice: the images at the same
priority as the small messages (``bulk=False``) and at ``DATA_LOW`` (``bulk=True``, what
``mini ros2`` does for the camera's ``image_raw`` topics). ``--hogs`` busy processes starve the CPU
meanwhile. Printed: small messages received of those sent, images received, the load average.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402
import zenoh  # noqa: E402

from mini_hw.ros2.node import Node  # noqa: E402
from mini_hw.zenoh_session.session import zenoh_config  # noqa: E402
from tests.drivers.zenoh.served import free_port  # noqa: E402

IMAGE_BYTES = 1280 * 720 * 3
IMAGE_HZ = 30.0
SMALL_PERIOD_S = 0.05
SUBSCRIBER_COST_S = 0.2


def one_run(bulk: bool, messages: int) -> tuple[int, int, int]:
    """(small messages received, sent, images received) with the images ``bulk`` or not."""
    port = free_port()
    robot = zenoh.open(zenoh_config(listen=[f"tcp/127.0.0.1:{port}"]))
    viewer = zenoh.open(zenoh_config(connect=[f"tcp/127.0.0.1:{port}"]))
    got = {"small": 0, "images": 0}

    def on_image(_: zenoh.Sample) -> None:
        got["images"] += 1
        end = time.perf_counter() + SUBSCRIBER_COST_S
        while time.perf_counter() < end:  # holds Zenoh's receiving thread, as a slow decoder does
            pass

    def on_small(_: zenoh.Sample) -> None:
        got["small"] += 1

    node = Node(robot, "bench", domain=0)
    images = node.create_publisher("/camera/color/image_raw", "sensor_msgs/msg/Image", bulk=bulk)
    small = node.create_publisher("/commands/refused", "std_msgs/msg/String")
    subs = [viewer.declare_subscriber(images.key, on_image), viewer.declare_subscriber(small.key, on_small)]
    time.sleep(1.0)  # the subscriptions reach the robot's session
    image = images.type.serialize(images.type.make(
        header={"stamp": node.stamp(), "frame_id": "camera_color"}, height=720, width=1280, encoding="bgr8",
        step=1280 * 3, data=np.zeros(IMAGE_BYTES, np.uint8)))  # fmt: skip
    text = small.type.make(data="/joint_goals: refused")
    stop = threading.Event()

    def stream() -> None:
        while not stop.is_set():
            images.publish_cdr(image)
            stop.wait(1.0 / IMAGE_HZ)

    streamer = threading.Thread(target=stream, daemon=True)
    streamer.start()
    for _ in range(messages):
        small.publish(text)
        time.sleep(SMALL_PERIOD_S)
    stop.set()
    streamer.join()
    time.sleep(1.0)  # what is queued arrives
    received = got["small"], messages, got["images"]
    for sub in subs:
        sub.undeclare()
    node.close()
    viewer.close()
    robot.close()
    return received


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--messages", type=int, default=200)
    parser.add_argument("--hogs", type=int, default=4, help="busy processes starving the CPU meanwhile")
    args = parser.parse_args()
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(args.hogs)]
    totals = {False: [0, 0], True: [0, 0]}
    try:
        print(f"{os.cpu_count()} CPUs, {args.hogs} busy processes; load {os.getloadavg()[0]:.1f}")
        for r in range(args.rounds):
            for bulk in (False, True):
                got, sent, frames = one_run(bulk, args.messages)
                totals[bulk][0] += sent - got
                totals[bulk][1] += sent
                name = "images at DATA_LOW (bulk)" if bulk else "images at DATA (same)   "
                print(f"round {r + 1}: {name}: small {got}/{sent} received, images {frames}; "
                      f"load {os.getloadavg()[0]:.1f}")  # fmt: skip
    finally:
        for hog in hogs:
            hog.kill()
    for bulk in (False, True):
        lost, sent = totals[bulk]
        print(f"{'bulk' if bulk else 'same'}: {lost} of {sent} small messages dropped")


if __name__ == "__main__":
    main()
