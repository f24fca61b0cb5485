"""What face identification costs on the robot's path, at the rate it runs (issue 20).

Runs the shipped entry point, ``mini_hw.cli.main(["sim-run", "--identify", ...])``, in this
process for ``--seconds`` of wall time on the real clock: ``mini run``'s service on the default
fakes (a 30 fps fake camera), with a simulated user wearing a photographed face in front of it
who comes and goes on their own (away, in the room with the face in view, seated with the face
out of view), so the identifier settles a new face several times and re-checks a settled one in
between. The robot's own detector finds the faces, the vote (``dms.perception.vote``) identifies
them at its own rate and under its CPU budget, the loop switches users. Nobody is enrolled, so
the user becomes ``guest-1`` and is then recognised at each return.

Three runs of the same user (same seeds), one after the other, in the same call:

- ``identity off``: ``sim-run`` without ``--identify``, the baseline;
- ``cpu_budget 0.10``: the shipped default;
- ``cpu_budget 1.0``: the budget lifted (one whole core allowed): the vote's own rate rules,
  one look every ``identify_every_s`` (0.3 s) while settling, as before the budget.

Reported per run: looks (faces embedded) per second and their CPU per wall second, both from the
vote's own counters (``IdentityVote.cpu_s``: ``time.thread_time`` summed around the embedder
and the lookup, in the detector's thread), beside this process's CPU per wall second
(``getrusage``: every thread, the fake camera's rendering, the detector and the DMS included);
each while **settling** (someone in front, the identity not settled: the next look comes at the
fast rate) and while **settled** (the next look is the recheck), from a sample of the vote's
state every 0.25 s (a look's CPU counts in the state it leaves the vote in: the look that
settles a face counts as settled, the interval it opens being a recheck's). Also: the spacing of
consecutive looks while settling (the 1/rate), the largest identification CPU in any 10 s window
of the run, and the mean CPU of one look. CPU seconds, not wall time, so the figures hold on a
shared machine; the load average is printed beside them.

    python benchmarks/bench_identity_path.py --seconds 90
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
from dataclasses import dataclass, field
from pathlib import Path

from dms.perception.vote import IdentityVote
from mini_hw.cli import main as mini

ROOT = Path(__file__).resolve().parents[1]

COMES_AND_GOES = """
[sim]
profile = "visitor"

[sim.profiles.visitor]
start = "room"
wander_mean_s = 8.0
walk_s = [1.0, 2.0]
sit_s = [1.0, 2.0]
sleep_move_mean_s = 8.0
sleep_move = "uniform"
answer_call_p = 0.5
linger_s = [2.0, 6.0]
leave_after_game_p = 0.5
"""
"""A user who moves on their own every ~8 s (to the room, face in view; seated, face out of
view; away, out of sight), whatever the robot does."""

SAMPLE_S = 0.25


def cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


@dataclass
class Run:
    label: str
    samples: list[tuple[float, float, float, str]] = field(default_factory=list)
    """(wall, process CPU, identification CPU, phase) every SAMPLE_S."""
    looks: list[tuple[float, float, bool]] = field(default_factory=list)
    """(clock time, CPU s, settled after it) of every look."""
    wall_s: float = 0.0
    cpu_s: float = 0.0
    rc: int = 0
    loads: tuple[float, float] = (0.0, 0.0)


def phase(vote: IdentityVote | None) -> str:
    if vote is None:
        return "off"
    if vote.settled:
        return "settled"
    return "settling" if vote.last.state != "nobody" else "nobody"


def measure(seconds: float, budget: float | None, seed: int) -> Run:
    run = Run("identity off" if budget is None else f"cpu_budget {budget:g}")
    votes: list[IdentityVote] = []
    observe = IdentityVote.observe

    def counted(self: IdentityVote, image, boxes, now):  # type: ignore[no-untyped-def]
        if not votes:
            votes.append(self)
        before = self.identified + self.unusable
        guess = observe(self, image, boxes, now)
        if self.identified + self.unusable > before:
            run.looks.append((now, self.last_cpu_s, self.settled))
        return guess

    done = threading.Event()

    def sample() -> None:
        while not done.wait(SAMPLE_S):
            vote = votes[0] if votes else None
            run.samples.append((time.monotonic(), cpu_s(), vote.cpu_s if vote else 0.0,
                                phase(vote) if budget is not None else "off"))  # fmt: skip

    IdentityVote.observe = counted  # type: ignore[method-assign]
    try:
        with tempfile.TemporaryDirectory() as tmp:
            config = Path(tmp) / "robot.toml"
            text = (ROOT / "configs" / "fake.toml").read_text(encoding="utf-8") + COMES_AND_GOES
            if budget is not None:
                text += f"\n[perception.identity.vote]\ncpu_budget = {budget}\n"
            config.write_text(text, encoding="utf-8")
            args = ["sim-run", "--config", str(config), "--db", str(Path(tmp) / "l.sqlite"), "--seed", str(seed),
                    "--user-seed", str(seed), "--duration", str(seconds), "--log-level", "error"]  # fmt: skip
            if budget is not None:
                args.append("--identify")
            load0 = os.getloadavg()[0]
            sampler = threading.Thread(target=sample, name="bench-sampler", daemon=True)
            sampler.start()
            wall0, cpu0 = time.monotonic(), cpu_s()
            run.rc = mini(args)
            run.wall_s, run.cpu_s = time.monotonic() - wall0, cpu_s() - cpu0
            done.set()
            sampler.join()
            run.loads = (load0, os.getloadavg()[0])
    finally:
        IdentityVote.observe = observe  # type: ignore[method-assign]
    return run


def by_phase(run: Run) -> dict[str, tuple[float, float, float]]:
    """phase -> (wall s, process CPU s, identification CPU s), each interval counted in the phase
    at its end."""
    out: dict[str, list[float]] = {}
    for (w0, c0, i0, _), (w1, c1, i1, p) in zip(run.samples, run.samples[1:], strict=False):
        acc = out.setdefault(p, [0.0, 0.0, 0.0])
        acc[0] += w1 - w0
        acc[1] += c1 - c0
        acc[2] += i1 - i0
    return {p: (a[0], a[1], a[2]) for p, a in out.items()}


def worst_window(run: Run, window_s: float = 10.0) -> float:
    """The most identification CPU in any ``window_s`` of the run (a window starting at a look)."""
    looks = run.looks
    return max((sum(c for t, c, _ in looks if t0 <= t < t0 + window_s) for t0, _, _ in looks), default=0.0)


def report(run: Run) -> list[str]:
    if run.rc != 0:
        return [f"| {run.label} | mini sim-run exited {run.rc} | | | | |"]
    looks = len(run.looks)
    per_look = 1000 * statistics.fmean(c for _, c, _ in run.looks) if looks else float("nan")
    ident = sum(c for _, c, _ in run.looks)
    gaps = [t1 - t0 for (t0, _, s0), (t1, _, _) in zip(run.looks, run.looks[1:], strict=False) if not s0 and t1 - t0 < 5]
    gap = f"{statistics.median(gaps):.2f} s (min {min(gaps):.2f})" if gaps else "-"
    rows = [f"| {run.label}, whole run | {run.wall_s:.0f} s | {looks / run.wall_s:.2f} | "
            f"**{100 * ident / run.wall_s:.1f} %** | {100 * run.cpu_s / run.wall_s:.1f} % | "
            f"{looks} looks, {per_look:.0f} ms CPU each; settling gap {gap}; worst 10 s: "
            f"{100 * worst_window(run) / 10:.1f} % | {run.loads[0]:.1f} -> {run.loads[1]:.1f} |"]  # fmt: skip
    phases = by_phase(run)
    for name in ("settling", "settled", "nobody"):
        if name not in phases:
            continue
        wall, proc, idcpu = phases[name]
        n = sum(1 for _, _, settled in run.looks if ("settled" if settled else "settling") == name)
        rows.append(f"| {run.label}, {name} | {wall:.0f} s | {n / wall:.2f} | **{100 * idcpu / wall:.1f} %** | "
                    f"{100 * proc / wall:.1f} % | | |")  # fmt: skip
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=90.0, help="wall seconds of each run (default 90)")
    ap.add_argument("--seed", type=int, default=2, help="seed of the robot and the user (default 2)")
    ap.add_argument("--budgets", type=float, nargs="*", default=[0.10, 1.0],
                    help="cpu_budget of the runs with identification (default 0.10 1.0)")  # fmt: skip
    args = ap.parse_args()
    one, five, _ = os.getloadavg()
    print(f"before: load average {one:.2f} (1 min), {five:.2f} (5 min), {os.cpu_count()} cores")
    print(f"\n### mini sim-run --identify on the default fakes, a user coming and going, {args.seconds:.0f} s each\n")
    print("| run, phase | wall | looks / s | identification CPU / wall (one core = 100 %) "
          "| process CPU / wall | looks | load 1 min |")  # fmt: skip
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for budget in [None, *args.budgets]:
        for row in report(measure(args.seconds, budget, args.seed)):
            print(row, flush=True)
    one, five, _ = os.getloadavg()
    print(f"\nafter: load average {one:.2f} (1 min), {five:.2f} (5 min)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
