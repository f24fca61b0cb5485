"""Benchmark: what the telemetry costs the decision loop, with and without recording, in one run.

Scenarios, each ``--ticks`` ticks of the paper's experiment (``tick_s`` = 1 s, oracle perception,
the fake robot on a simulated clock, seed 0), interleaved ``--repeat`` times so machine noise hits
them alike:

- ``baseline``: nobody subscribed (the fast path: one attribute test per publish point);
- ``record``: every channel into an MCAP file (``FoxgloveSink.record``, what ``--record`` does);
- ``record+live``: the same plus Foxglove's WebSocket server (no client connected);
- ``camera``: camera perception, frames read every tick and recorded at ``--camera-rate`` Hz
  (fewer ticks: the detector itself dominates), with and without recording.

For each: wall time per tick (median of the repeats), the recording's extra time per tick, that
extra as a share of the loop's compute time and of the paper's 1 s tick period (what the robot's
loop has per tick), and the MCAP size.

    python benchmarks/bench_telemetry.py [--ticks 22200] [--repeat 3] [--camera-ticks 120] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from dms.simulation.sim import Simulation  # noqa: E402
from dms.telemetry.foxglove_sink import FoxgloveSink  # noqa: E402


def run_once(ticks: int, mode: str, tmp: str, perception: str = "oracle", camera_rate: float = 1.0) -> dict[str, Any]:
    simulation = Simulation(seed=0, perception=perception)
    sink = None
    path = os.path.join(tmp, f"{mode}-{perception}.mcap")
    if mode != "baseline":
        sink = FoxgloveSink(camera_rate_hz=camera_rate)
        sink.record(path, {"seed": 0})
        if mode == "record+live":
            sink.serve("127.0.0.1", 0)
    t0 = time.perf_counter()
    simulation.run(duration_s=float(ticks))
    if sink is not None:
        sink.close()  # finishing the file is part of the cost
    wall = time.perf_counter() - t0
    simulation.close()
    size = os.path.getsize(path) if sink is not None else 0
    messages = sink.messages if sink is not None else 0
    if sink is not None:
        os.remove(path)
    return {"wall_s": wall, "us_per_tick": wall / ticks * 1e6, "mcap_bytes": size, "messages": messages}


def scenario(ticks: int, modes: list[str], repeat: int, perception: str, camera_rate: float) -> dict[str, Any]:
    runs: dict[str, list[dict[str, Any]]] = {m: [] for m in modes}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeat):
            for mode in modes:
                runs[mode].append(run_once(ticks, mode, tmp, perception, camera_rate))
    out: dict[str, Any] = {}
    base = statistics.median(r["us_per_tick"] for r in runs["baseline"])
    for mode in modes:
        us = statistics.median(r["us_per_tick"] for r in runs[mode])
        extra = us - base
        out[mode] = {
            "us_per_tick": round(us, 2),
            "extra_us_per_tick": round(extra, 2),
            "extra_pct_of_compute": round(100 * extra / base, 1),
            "extra_pct_of_1s_tick": round(100 * extra / 1e6, 4),
            "mcap_mb": round(runs[mode][-1]["mcap_bytes"] / 1e6, 2),
            "messages": runs[mode][-1]["messages"],
        }
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ticks", type=int, default=22200, help="ticks of the oracle scenario (default: all 370 min)")
    ap.add_argument("--camera-ticks", type=int, default=120, help="ticks of the camera scenario (0: skip)")
    ap.add_argument("--camera-rate", type=float, default=1.0, help="frames per second recorded (default 1)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args()
    result: dict[str, Any] = {
        "machine": f"{platform.python_version()} {platform.system()} {platform.machine()}, {os.cpu_count()} cores",
        "oracle": scenario(args.ticks, ["baseline", "record", "record+live"], args.repeat, "oracle", args.camera_rate),
    }
    if args.camera_ticks:
        result["camera"] = scenario(args.camera_ticks, ["baseline", "record"], args.repeat, "camera", args.camera_rate)
    print(json.dumps(result, indent=2))
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
