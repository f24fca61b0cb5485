"""The expected outcome of issue 3 over seeds 0-9 (too slow for the test suite's budget when run
with its outputs; the same check as ``mini sim seeds``).

    python benchmarks/check_seeds.py [--seeds 0-9] [--jobs 2] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import sys

from dms.simulation.check import check_seeds, format_check
from dms.simulation.cli import parse_seeds


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0-9")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--config", metavar="FILE")
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args()
    check = check_seeds(parse_seeds(args.seeds), config=args.config, jobs=args.jobs)
    print(format_check(check))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(check, f, indent=2)
    return 0 if check["passed"] else 1


if __name__ == "__main__":
    sys.exit(main())
