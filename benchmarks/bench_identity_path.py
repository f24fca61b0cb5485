"""What face identification costs on the robot's path, at the rate it runs (issue 20).

Runs the shipped entry point, ``mini_hw.cli.main(["sim-run", "--identify", ...])``, in this
process for ``--seconds`` of wall time on the real clock: ``mini run``'s service on the default
fakes (a 30 fps fake camera), with a simulated user wearing a photographed face in front of it
who comes and goes on their own (away, in the room with the face in view, seated with the face
out of view), so the identifier settles a new face several times and re-checks a settled one in
between (``forget_after_s = 3``: each return after 3 s out of sight is identified afresh). The
robot's own detector finds the faces, the vote (``dms.perception.vote``) identifies them at its
own rate and under its CPU budget, the loop switches users.

Five runs of the same user (same seeds), one after the other, in the same call:

- ``identity off``: ``sim-run`` without ``--identify``, the baseline;
- ``cpu_budget 0.1``: the shipped default, ``enrolled`` (the user's face enrolled from its
  photograph first, ``mini users enroll``: three agreeing looks settle it) and ``unknown``
  (nobody enrolled: the face stays unknown ``guest_after_s``, 10 s of looks, becomes
  ``guest-1``, and is recognised at each return);
- ``cpu_budget 1``: the same two with the budget lifted (one whole core allowed): the vote's own
  rate rules, one look every ``identify_every_s`` (0.3 s) while settling, as before the budget.

Reported per run: looks (faces embedded) per second and their CPU per wall second, both from the
vote's own counters (``IdentityVote.cpu_s``: ``time.thread_time`` summed around the embedder
and the lookup, in the detector's thread), beside this process's CPU per wall second
(``getrusage``: every thread, the fake camera's rendering, the detector and the DMS included);
each while **settling** (from each look that left the vote unsettled to the next look, when
that came within 5 s: the vote looking at a face at its fast rate, the CPU of the look that
opens each span over the span) and while **settled** (the 0.25 s samples of the vote's state
that end settled: the next look is the recheck). Also: the spacing of consecutive
looks while settling (the 1/rate), the largest identification CPU in any 10 s window
of the run, and the mean CPU of one look. CPU seconds, not wall time, so the figures hold on a
shared machine; the load average is printed beside them.

    python benchmarks/bench_identity_path.py --seconds 120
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
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from dms.perception.face import Box
from dms.perception.identity import IdentityGuess
from dms.perception.vote import IdentityVote
from hal_fakes.world.faces import DEFAULT_FACE, face_photo
from mini_hw.cli import main as mini

ROOT = Path(__file__).resolve().parents[1]

COMES_AND_GOES = """
[sim]
profile = "visitor"

[sim.profiles.visitor]
start = "room"
wander_mean_s = 3.0
walk_s = [1.0, 2.0]
sit_s = [1.0, 2.0]
sleep_move_mean_s = 3.0
sleep_move = "uniform"
answer_call_p = 0.5
linger_s = [2.0, 6.0]
leave_after_game_p = 0.5
"""
"""A user who moves on their own every few seconds (to the room, face in view; seated, face out
of view; away, out of sight), whatever the robot does."""

FORGET = """
[perception.identity.vote]
forget_after_s = 3.0
"""
"""Out of sight 3 s ends the person (default 10 s), so each return is identified afresh, as a new
person's arrival would be: more faces settled in one run."""

SAMPLE_S = 0.25


def cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


@dataclass
class Run:
    label: str
    samples: list[tuple[float, float, float, str]] = field(default_factory=list)
    """(wall, process CPU, identification CPU, phase) every SAMPLE_S."""
    looks: list[tuple[float, float, bool, bool]] = field(default_factory=list)
    """(wall time at its start, CPU s, settled before it, settled after it) of every look."""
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


def measure(seconds: float, budget: float | None, seed: int, *, enrolled: bool = False) -> Run:
    label = "identity off" if budget is None else f"cpu_budget {budget:g}, {'enrolled' if enrolled else 'unknown'}"
    run = Run(label)
    votes: list[IdentityVote] = []
    observe = IdentityVote.observe

    def counted(self: IdentityVote, image: NDArray[np.uint8], boxes: Sequence[Box], now: float) -> IdentityGuess | None:
        if not votes:
            votes.append(self)
        before, settled, wall = self.identified + self.unusable, self.settled, time.monotonic()
        guess = observe(self, image, boxes, now)
        if self.identified + self.unusable > before:
            run.looks.append((wall, self.last_cpu_s, settled, self.settled))
        return guess

    done = threading.Event()

    def sample() -> None:
        while not done.wait(SAMPLE_S):
            vote = votes[0] if votes else None
            run.samples.append((time.monotonic(), cpu_s(), vote.cpu_s if vote else 0.0,
                                phase(vote) if budget is not None else "off"))  # fmt: skip

    IdentityVote.observe = counted  # type: ignore[method-assign,assignment]
    try:
        with tempfile.TemporaryDirectory() as tmp:
            config = Path(tmp) / "robot.toml"
            text = (ROOT / "configs" / "fake.toml").read_text(encoding="utf-8") + COMES_AND_GOES
            if budget is not None:
                text += f"{FORGET}cpu_budget = {budget}\n"
            config.write_text(text, encoding="utf-8")
            db = str(Path(tmp) / "l.sqlite")
            if enrolled:  # the user's face enrolled from its photograph, as a person would be
                photo = str(face_photo(DEFAULT_FACE).path)
                if mini(["users", "enroll", "visitor", photo, "--db", db]) != 0:
                    raise SystemExit(f"mini users enroll visitor {photo} failed")
            args = ["sim-run", "--config", str(config), "--db", db, "--seed", str(seed), "--user-seed", str(seed),
                    "--duration", str(seconds), "--log-level", "error"]  # fmt: skip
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


def settling_spans(run: Run) -> list[tuple[float, float, float]]:
    """(start, end, CPU s) from each look that left the vote unsettled to the next look, when that
    came within 5 s (the vote looking at a face it has not settled yet: the fast rate)."""
    pairs = zip(run.looks, run.looks[1:], strict=False)
    return [(a[0], b[0], a[1]) for a, b in pairs if not a[3] and b[0] - a[0] < 5.0]


def process_cpu_in(run: Run, spans: Sequence[tuple[float, float, float]]) -> tuple[float, float]:
    """(wall s, process CPU s) of the samples' intervals whose middle falls in one of ``spans``."""
    wall = cpu = 0.0
    for (w0, c0, _, _), (w1, c1, _, _) in zip(run.samples, run.samples[1:], strict=False):
        if any(a <= (w0 + w1) / 2 < b for a, b, _ in spans):
            wall, cpu = wall + w1 - w0, cpu + c1 - c0
    return wall, cpu


def settled_phase(run: Run) -> tuple[float, float, float]:
    """(wall s, process CPU s, identification CPU s) of the sample intervals that end settled."""
    wall = cpu = ident = 0.0
    for (w0, c0, i0, _), (w1, c1, i1, p) in zip(run.samples, run.samples[1:], strict=False):
        if p == "settled":
            wall, cpu, ident = wall + w1 - w0, cpu + c1 - c0, ident + i1 - i0
    return wall, cpu, ident


def worst_window(run: Run, window_s: float = 10.0) -> float:
    """The most identification CPU in any ``window_s`` of the run (a window starting at a look)."""
    looks = run.looks
    return max((sum(look[1] for look in looks if t0 <= look[0] < t0 + window_s) for t0, *_ in looks), default=0.0)


def settling_times(run: Run) -> list[float]:
    """Seconds from each look that found the vote unsettled (after a settled one, or at the start)
    to the look that settled it (the person may have been out of view meanwhile)."""
    times, start = [], None
    for t, _, before, after in run.looks:
        if start is None and not before:
            start = t
        if start is not None and after:
            times.append(t - start)
            start = None
    return times


def report(run: Run) -> list[str]:
    if run.rc != 0:
        return [f"| {run.label} | mini sim-run exited {run.rc} | | | | |"]
    looks = len(run.looks)
    per_look = 1000 * statistics.fmean(look[1] for look in run.looks) if looks else float("nan")
    ident = sum(look[1] for look in run.looks)
    gaps = [b[0] - a[0] for a, b in zip(run.looks, run.looks[1:], strict=False) if not a[3] and b[0] - a[0] < 5]
    gap = f"{statistics.median(gaps):.2f} s (min {min(gaps):.2f})" if gaps else "-"
    settle = ", ".join(f"{s:.1f}" for s in settling_times(run)) or "-"
    rows = [f"| {run.label}, whole run | {run.wall_s:.0f} s | {looks / run.wall_s:.2f} | "
            f"**{100 * ident / run.wall_s:.1f} %** | {100 * run.cpu_s / run.wall_s:.1f} % | "
            f"{looks} looks, {per_look:.0f} ms CPU each; settling gap {gap}; settled after {settle} s; "
            f"worst 10 s: {100 * worst_window(run) / 10:.1f} % | {run.loads[0]:.1f} -> {run.loads[1]:.1f} |"
            ]  # fmt: skip
    spans = settling_spans(run)
    if spans:
        span_s = sum(b - a for a, b, _ in spans)
        wall, proc = process_cpu_in(run, spans)
        rows.append(f"| {run.label}, settling | {span_s:.0f} s | {len(spans) / span_s:.2f} | "
                    f"**{100 * sum(c for _, _, c in spans) / span_s:.1f} %** | "
                    f"{100 * proc / wall if wall else float('nan'):.1f} % | | |")  # fmt: skip
    wall, proc, ident = settled_phase(run)
    if wall:
        n = sum(1 for look in run.looks if look[2] and look[3])
        rows.append(f"| {run.label}, settled | {wall:.0f} s | {n / wall:.2f} | **{100 * ident / wall:.1f} %** | "
                    f"{100 * proc / wall:.1f} % | | |")  # fmt: skip
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=120.0, help="wall seconds of each run (default 120)")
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
    runs = [(None, False)] + [(b, e) for b in args.budgets for e in (True, False)]
    for budget, enrolled in runs:
        for row in report(measure(args.seconds, budget, args.seed, enrolled=enrolled)):
            print(row, flush=True)
    one, five, _ = os.getloadavg()
    print(f"\nafter: load average {one:.2f} (1 min), {five:.2f} (5 min)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
