"""Benchmark: the whole paper experiment (370 simulated minutes) on the fake robot.

Targets (issue 3): at least 10,000 times faster than real time on one core, i.e. under 2.2 s of
wall time, and under 150 MB peak memory. Each measurement runs in a fresh subprocess so its peak
RSS (``ru_maxrss``) is its own; the trace is streamed to a file as ``mini sim paper`` does.

    python benchmarks/bench_sim.py [--seeds 0 1 2] [--repeat 3] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import tempfile

CHILD = r"""
import json, os, resource, sys, time
t0 = time.perf_counter()
from dms.simulation.sim import run_paper
t_import = time.perf_counter() - t0
seed, path = int(sys.argv[1]), sys.argv[2]
t1 = time.perf_counter()
with open(path, "w", encoding="utf-8", newline="") as trace:
    result = run_paper(seed, trace=trace)
wall = time.perf_counter() - t1
peak_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"seed": seed, "wall_s": wall, "loop_wall_s": result.wall_s, "import_s": t_import,
                  "simulated_s": result.simulated_s, "peak_rss_mb": peak_kb / 1024.0,
                  "trace_bytes": os.path.getsize(path)}))
"""


def measure(seed: int) -> dict[str, float]:
    with tempfile.TemporaryDirectory() as tmp:
        out = subprocess.run(
            [sys.executable, "-c", CHILD, str(seed), f"{tmp}/trace.csv"], check=True, capture_output=True, text=True
        )
    return json.loads(out.stdout)  # type: ignore[no-any-return]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args()
    rows = [measure(s) for s in args.seeds for _ in range(args.repeat)]
    for r in rows:
        speed = r["simulated_s"] / r["wall_s"]
        print(f"seed {r['seed']}: {r['simulated_s'] / 60:.0f} min simulated in {r['wall_s']:.3f} s "
              f"(loop {r['loop_wall_s']:.3f} s, x{speed:,.0f} real time), peak RSS {r['peak_rss_mb']:.1f} MB, "
              f"import {r['import_s']:.2f} s")  # fmt: skip
    worst_wall = max(r["wall_s"] for r in rows)
    worst_mem = max(r["peak_rss_mb"] for r in rows)
    ok = worst_wall < 2.2 and worst_mem < 150
    print(
        f"worst: {worst_wall:.3f} s wall, {worst_mem:.1f} MB peak -> {'PASS' if ok else 'FAIL'} "
        f"(targets < 2.2 s, < 150 MB); {platform.processor() or platform.machine()}, Python {platform.python_version()}"
    )
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(
                {"runs": rows, "worst_wall_s": worst_wall, "worst_peak_rss_mb": worst_mem, "pass": ok}, f, indent=2
            )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
