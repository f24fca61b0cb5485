"""The expected outcome of the experiment, checked over several seeds.

Criteria (issue 3): the policy of Figure 8 in at least 8 of 10 seeds (80 % of the seeds run);
exploitation mean wellbeing above 85 % with a smaller standard deviation than exploration;
exploration mean between 55 % and 80 %. The wellbeing criteria are checked on the average over the
seeds of each seed's statistic, and reported per seed.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from dms.simulation.sim import PAPER_POLICY, matches_paper_policy


def _run(job: tuple[int, str | None, str, str | None]) -> dict[str, Any]:
    seed, config, perception, out = job
    from dms.params import DmsParams
    from dms.simulation.sim import Simulation
    from hal_fakes.sim_user import SimParams
    from mini_hw.config import load_config

    cfg = load_config(config)
    params, sim = cfg.section("dms", DmsParams), cfg.section("sim", SimParams)
    if out is not None:
        from dms.simulation.report import write_outputs

        path = Path(out) / f"seed-{seed}"
        path.mkdir(parents=True, exist_ok=True)
        with (path / "trace.csv").open("w", encoding="utf-8", newline="") as trace:
            simulation = Simulation(params, sim, seed=seed, perception=perception, trace=trace)
            try:
                result = simulation.run()
            finally:
                simulation.close()
        return write_outputs(result, path, perception=perception)
    simulation = Simulation(params, sim, seed=seed, perception=perception)
    try:
        return simulation.run().summary()
    finally:
        simulation.close()


def check_seeds(
    seeds: Sequence[int],
    *,
    config: str | None = None,
    perception: str = "oracle",
    jobs: int = 1,
    out: Path | None = None,
    quiet: bool = True,
) -> dict[str, Any]:
    """Run the experiment for every seed and evaluate the criteria; returns a JSON-able dict."""
    work = [(s, config, perception, str(out) if out is not None else None) for s in seeds]
    if jobs > 1:
        with ProcessPoolExecutor(jobs) as pool:
            summaries = list(pool.map(_run, work))
    else:
        summaries = [_run(w) for w in work]
    return evaluate(summaries)


def evaluate(summaries: Sequence[dict[str, Any]]) -> dict[str, Any]:
    n = len(summaries)
    matches = [bool(matches_paper_policy(s["policy"])) for s in summaries]
    ex = [s["exploration"]["wellbeing_mean"] for s in summaries]
    ex_sd = [s["exploration"]["wellbeing_std"] for s in summaries]
    ix = [s["exploitation"]["wellbeing_mean"] for s in summaries]
    ix_sd = [s["exploitation"]["wellbeing_std"] for s in summaries]
    cells: dict[str, dict[str, int]] = {}
    for s in summaries:
        for m, row in s["policy"].items():
            for p, a in row.items():
                c = cells.setdefault(f"{m}.{p}", {})
                c[a] = c.get(a, 0) + 1
    need = math.ceil(0.8 * n)
    mean = statistics.fmean
    criteria = {
        f"policy of Figure 8 in >= {need} of {n} seeds": sum(matches) >= need,
        "exploitation mean > 85 %": mean(ix) > 85.0,
        "exploitation std < exploration std": mean(ix_sd) < mean(ex_sd),
        "exploration mean in [55, 80] %": 55.0 <= mean(ex) <= 80.0,
    }
    return {
        "seeds": [s["seed"] for s in summaries],
        "policy_matches": sum(matches),
        "per_seed": [
            {
                "seed": s["seed"],
                "matches": m,
                "exploration": s["exploration"],
                "exploitation": s["exploitation"],
                "wrong_cells": {
                    f"{mot}.{pos}": a
                    for mot, row in s["policy"].items()
                    for pos, a in row.items()
                    if PAPER_POLICY.get(mot, {}).get(pos, a) != a
                },
                "wall_s": s["wall_s"],
            }
            for s, m in zip(summaries, matches, strict=True)
        ],
        "cells": cells,
        "exploration_mean": mean(ex),
        "exploration_std": mean(ex_sd),
        "exploitation_mean": mean(ix),
        "exploitation_std": mean(ix_sd),
        "criteria": criteria,
        "passed": all(criteria.values()),
    }


def format_check(check: dict[str, Any]) -> str:
    lines = ["seed  fig8  exploration       exploitation      wrong cells"]
    for r in check["per_seed"]:
        e, x = r["exploration"], r["exploitation"]
        wrong = ", ".join(f"{k}={v}" for k, v in r["wrong_cells"].items()) or "-"
        lines.append(
            f"{r['seed']:4}  {'yes' if r['matches'] else 'no ':4}  "
            f"{e['wellbeing_mean']:6.2f} +- {e['wellbeing_std']:5.2f}"
            f"   {x['wellbeing_mean']:6.2f} +- {x['wellbeing_std']:5.2f}   {wrong}"
        )
    lines.append(
        f"mean  {check['policy_matches']}/{len(check['seeds'])}  {check['exploration_mean']:6.2f} +- "
        f"{check['exploration_std']:5.2f}   {check['exploitation_mean']:6.2f} +- {check['exploitation_std']:5.2f}"
    )
    lines.append("cells: " + "; ".join(f"{k}: {v}" for k, v in check["cells"].items()))
    for name, ok in check["criteria"].items():
        lines.append(f"[{'PASS' if ok else 'FAIL'}] {name}")
    return "\n".join(lines)
