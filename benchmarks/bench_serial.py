"""Serial driver benchmark: packet codec speed, the servo control cycle over a pty, eye drawing.

Run by hand (not a test)::

    python benchmarks/bench_serial.py [--cycles 3000]

The emulators run as separate processes (``python -m hal_fakes.emulators.dynamixel`` /
``...goldelox``), as a real device would be another piece of hardware, so the numbers include
the pty round trips and the emulator's own parsing. A pty does not pace bytes at the baud rate,
so the benchmark also prints the wire-time bound: the cycle rate the bytes alone would allow on
a real 1 Mbps bus.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import time
import timeit
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import cast

from drivers.dynamixel import protocol2 as p2
from drivers.dynamixel.bus import BITS_PER_BYTE
from drivers.dynamixel.codec import Protocol2
from drivers.dynamixel.control_table import X_SERIES
from drivers.dynamixel.servos import DynamixelParams, DynamixelServos
from drivers.goldelox.commands import GOLDELOX
from drivers.goldelox.eyes import GoldeloxEyes, GoldeloxParams
from mini_hw.devices.eye_expressions import expression_shapes
from mini_hw.devices.eyes import Expression

IDS = [1, 2, 3, 4, 5]
BAUD = 1_000_000


def per_call_us(fn: Callable[[], object], number: int = 20000) -> float:
    """Best of 5 runs, microseconds per call."""
    return min(timeit.repeat(fn, number=number, repeat=5)) / number * 1e6


def bench_codec() -> dict[str, float]:
    codec = Protocol2()
    goal = X_SERIES.item("goal_position")
    goals = {i: goal.encode(2048 + 10 * i) for i in IDS}
    present = X_SERIES.item("present_position")
    status = p2.encode_status(3, 0, present.encode(2100))
    statuses = b"".join(p2.encode_status(i, 0, present.encode(2000 + i)) for i in IDS)

    def sync_write() -> bytes:
        return codec.encode_instruction(0xFE, p2.Instruction.SYNC_WRITE, codec.sync_write_params(116, 4, goals))

    def sync_read() -> bytes:
        return codec.encode_instruction(0xFE, p2.Instruction.SYNC_READ, codec.sync_read_params(132, 4, IDS))

    def decode_one() -> object:
        return codec.status(p2.PacketParser().feed(status)[0])

    def decode_five() -> object:
        return [codec.status(p) for p in p2.PacketParser().feed(statuses)]

    def read_pair() -> object:
        codec.encode_instruction(3, p2.Instruction.READ, codec.read_params(132, 4))
        return codec.status(p2.PacketParser().feed(status)[0])

    return {
        "encode SYNC_WRITE, 5 goals": per_call_us(sync_write),
        "encode SYNC_READ, 5 ids": per_call_us(sync_read),
        "decode 1 status packet": per_call_us(decode_one),
        "decode 5 status packets (one sync-read reply)": per_call_us(decode_five),
        "encode READ + decode its status": per_call_us(read_pair),
        "full cycle codec (both encodes + 5 decodes)": per_call_us(
            lambda: (sync_write(), sync_read(), decode_five()), number=5000
        ),
    }


@contextmanager
def emulator(module: str, *args: str) -> Iterator[str]:
    proc = subprocess.Popen([sys.executable, "-m", module, *args], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        yield proc.stdout.readline().strip()
    finally:
        proc.terminate()
        proc.wait(10)


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def bench_cycle(cycles: int) -> dict[str, object]:
    out: dict[str, object] = {}
    with emulator("hal_fakes.emulators.dynamixel", "--ids", ",".join(map(str, IDS))) as path:
        servos = DynamixelServos(DynamixelParams(port=path, baudrate=BAUD, timeout_s=0.05))
        servos.open()
        bus = servos.bus
        goal = servos.table.item("goal_position")
        present = servos.table.item("present_position")
        for _ in range(200):  # warm up
            bus.sync_write(goal.address, goal.size, {i: goal.encode(2048) for i in IDS})
            bus.sync_read(present.address, present.size, IDS)

        # 1. The bus cycle: one SYNC_WRITE of 5 goals + one SYNC_READ of 5 present positions.
        tx0, rx0 = bus.stats.tx_bytes, bus.stats.rx_bytes
        times = []
        for k in range(cycles):
            t = time.perf_counter()
            bus.sync_write(goal.address, goal.size, {i: goal.encode(2048 + (k % 50)) for i in IDS})
            bus.sync_read(present.address, present.size, IDS)
            times.append(time.perf_counter() - t)
        tx = (bus.stats.tx_bytes - tx0) / cycles
        rx = (bus.stats.rx_bytes - rx0) / cycles
        out["bus cycle"] = times
        out["bytes"] = (tx, rx)

        # 2. Through the HAL: move() (which reads positions first, for duration planning) + positions().
        targets = {j: 0.0 for j in servos.joints}
        times = []
        tx0 = bus.stats.tx_bytes + bus.stats.rx_bytes
        for k in range(cycles):
            t = time.perf_counter()
            servos.move({j: v + (k % 10) for j, v in targets.items()})
            servos.positions()
            times.append(time.perf_counter() - t)
        out["hal cycle"] = times
        out["hal bytes"] = (bus.stats.tx_bytes + bus.stats.rx_bytes - tx0) / cycles
        out["retries"] = bus.stats.retries
        servos.close()
    return out


def bench_paced(cycles: int, return_delay_us: int | None) -> tuple[list[float], float]:
    """The bus cycle against an emulator that delays replies by their wire time and return delay."""
    args = ["--ids", ",".join(map(str, IDS)), "--pace", "--baudrate", str(BAUD)]
    with emulator("hal_fakes.emulators.dynamixel", *args) as path:
        params = DynamixelParams(port=path, baudrate=BAUD, timeout_s=0.05, return_delay_us=return_delay_us)
        servos = DynamixelServos(params)
        servos.open()
        bus = servos.bus
        goal = servos.table.item("goal_position")
        present = servos.table.item("present_position")
        times = []
        for k in range(cycles):
            t = time.perf_counter()
            bus.sync_write(goal.address, goal.size, {i: goal.encode(2048 + (k % 50)) for i in IDS})
            bus.sync_read(present.address, present.size, IDS)
            times.append(time.perf_counter() - t)
        retries = bus.stats.retries
        servos.close()
    return times, retries


def bench_eyes(rounds: int, *, pace: bool = False, run_baudrate: int | None = None) -> dict[str, tuple[float, int]]:
    results: dict[str, tuple[float, int]] = {}
    args = ["--pace", "--baudrate", "9600"] if pace else ["--baudrate", "0"]
    with (
        emulator("hal_fakes.emulators.goldelox", *args) as left,
        emulator("hal_fakes.emulators.goldelox", *args) as right,
    ):
        eyes = GoldeloxEyes(GoldeloxParams(left_port=left, right_port=right, run_baudrate=run_baudrate))
        eyes.open()
        display = eyes.display("left")
        for expression in Expression:
            sent0 = display.tx_bytes
            times = []
            for _ in range(rounds):
                t = time.perf_counter()
                eyes.show(expression, "left")
                times.append(time.perf_counter() - t)
            per_show = (display.tx_bytes - sent0) // rounds
            results[expression.value] = (statistics.median(times), per_show)
        eyes.close()
    return results


def expression_bytes(expression: Expression) -> int:
    """Bytes one expression costs from a clear screen (BGcolour sent once + every command)."""
    total = 0
    for shape in expression_shapes(expression, "left"):
        name = type(shape).__name__
        args = {"Clear": 0, "Circle": 4, "Rectangle": 5, "Line": 5}[name]
        total += 2 + 2 * args + (4 if name == "Clear" else 0)
    return total


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=3000)
    parser.add_argument("--eye-rounds", type=int, default=20)
    args = parser.parse_args()
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}, {platform.system()}"
    )

    print("\n## packet codec (Protocol 2.0), microseconds per call")
    for name, us in bench_codec().items():
        print(f"  {name:48} {us:7.2f} us")

    cycle = bench_cycle(args.cycles)
    times = cycle["bus cycle"]
    assert isinstance(times, list)
    tx, rx = cast(tuple[float, float], cycle["bytes"])
    wire_s = (tx + rx) * BITS_PER_BYTE / BAUD
    delay_s = len(IDS) * 250 * 2e-6  # X-series default Return Delay Time: 250 x 2 us per status
    print(f"\n## servo cycle over the emulator's pty ({args.cycles} cycles, {BAUD} baud configured)")
    print(
        f"  sync-write 5 goals + sync-read 5 positions: median {statistics.median(times) * 1e3:.3f} ms, "
        f"p99 {percentile(times, 0.99) * 1e3:.3f} ms, max {max(times) * 1e3:.3f} ms "
        f"-> {1 / statistics.mean(times):.0f} Hz"
    )
    print(f"  bytes per cycle: {tx:.0f} out + {rx:.0f} in = {tx + rx:.0f}")
    print(
        f"  wire-time bound at 1 Mbps (8N1): {wire_s * 1e3:.3f} ms -> {1 / wire_s:.0f} Hz; with the X-series "
        f"default return delay (500 us per status): {1 / (wire_s + delay_s):.0f} Hz"
    )
    hal = cycle["hal cycle"]
    assert isinstance(hal, list)
    print(
        f"  through the HAL (move() + positions()): median {statistics.median(hal) * 1e3:.3f} ms, "
        f"p99 {percentile(hal, 0.99) * 1e3:.3f} ms -> {1 / statistics.mean(hal):.0f} Hz, "
        f"{cycle['hal bytes']:.0f} bytes per cycle"
    )
    print(f"  retries during the run: {cycle['retries']}")

    print("\n## servo cycle against the paced emulator (replies delayed by wire time + return delay)")
    for delay in (None, 0):
        paced, retries = bench_paced(max(500, args.cycles // 3), delay)
        label = "factory return delay (500 us)" if delay is None else "return_delay_us = 0"
        print(
            f"  {label:30} median {statistics.median(paced) * 1e3:.3f} ms, p99 {percentile(paced, 0.99) * 1e3:.3f} ms "
            f"-> {1 / statistics.mean(paced):.0f} Hz (retries {retries})"
        )

    print("\n## eyes against paced emulators (real cable timing), median per expression on one eye")
    for rate in (None, 115200):
        label = "9600 baud" if rate is None else f"{rate} baud"
        paced_eyes = bench_eyes(3, pace=True, run_baudrate=rate)
        print(f"  {label:12} " + ", ".join(f"{n} {m * 1e3:.1f} ms" for n, (m, _) in paced_eyes.items()))

    print("\n## eyes: one expression on one eye over the emulator's pty")
    for name, (median, sent) in bench_eyes(args.eye_rounds).items():
        bits = expression_bytes(Expression(name)) * BITS_PER_BYTE
        print(
            f"  {name:10} median {median * 1e3:6.2f} ms, {sent:4d} bytes sent; wire time from a clear "
            f"screen at 9600 baud {bits / 9600 * 1e3:6.1f} ms, at 115200 {bits / 115200 * 1e3:5.1f} ms"
        )
    assert GOLDELOX.baud_divisors[115200] == 25
    return 0


if __name__ == "__main__":
    sys.exit(main())
