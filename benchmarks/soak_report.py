"""What the fault soak measured (:func:`benchmarks.soak.run_soak`), and whether it passed.

A :class:`SoakReport` holds the figures of one soak: ticks missed, decisions made against those in
the learning database, each injected outage with how soon its device was back, the decision rate
with the CAN server down against the control cycles (:mod:`benchmarks.soak_rate`), the final
torque read over the wire; :meth:`SoakReport.lines` prints them and :attr:`SoakReport.passed` is
the targets of issues 17 and 18 over them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from benchmarks.soak_rate import RateComparison

WITHIN_1S = ("bodyboard", "can")
"""The outages whose devices must be back within 1 s of the emulator's return (touch and LEDs); the
camera needs its start sequence (82 extension-unit steps, one a depth frame) after it reopens."""


@dataclass
class Outage:
    emulator: str
    down_at: float
    up_at: float | None = None
    reported: bool = False
    recovered_after_s: float | None = None
    """Seconds from the emulator serving again to its device being back (the driver's own time)."""
    logged_after_s: float | None = None
    """Seconds from the emulator serving again to the loop logging the device back."""


@dataclass
class SoakReport:
    duration_s: float
    cycles: int
    ticks: int = 0
    ticks_missed: int = 0
    decisions_made: int = 0
    decisions_in_db: int = 0
    outages: list[Outage] = field(default_factory=list)
    garbage_bursts: int = 0
    can_floods: int = 0
    can_frames_flooded: int = 0
    db_locks: int = 0
    db_busy_reported: int = 0
    exit_code: int | None = None
    stop_s: float = 0.0
    torque_after: dict[int, int] = field(default_factory=dict)
    tracebacks: int = 0
    log_lines: int = 0
    user_moves: dict[str, int] = field(default_factory=dict)
    """How often the person moved to each place in front of the camera."""
    spoken: int = 0
    touched: int = 0
    rate_normal: float = 0.0
    """Decisions a second in the control windows (:data:`benchmarks.soak.CAN_DOWN` of the cycles whose CAN server
    stays up)."""
    rate: RateComparison = field(default_factory=RateComparison)
    """The decisions of the outage and control spans, compared (:mod:`benchmarks.soak_rate`)."""
    rate_overall: float = 0.0
    """Decisions a second over the whole run."""
    control_windows: list[tuple[float, float]] = field(default_factory=list)
    """The harness's clock from the offset :data:`benchmarks.soak.CAN_DOWN` starts to the one it ends, in the cycles
    whose CAN server stays up ..."""
    lost_windows: list[tuple[float, float]] = field(default_factory=list)
    """... and in the cycles whose CAN server is down then (the same span: its restart is after)."""
    commits: list[tuple[float, int]] = field(default_factory=list)
    """(harness time, decisions) of each commit line of the service."""
    rate_bus_lost: float = 0.0
    """Decisions a second while the CAN server is down (the LEDs cannot be driven)."""
    visits: dict[tuple[str, str], int] = field(default_factory=dict)
    """Decisions in the database by (user position, action): the Q-table's visit counts."""
    could_not_run: dict[str, int] = field(default_factory=dict)
    """Behaviours that could not run (not learned), by the device that stopped them."""
    decorations_skipped: int = 0
    """Devices that failed under a behaviour which went on without them (said once per failure)."""

    @property
    def visits_of_actions(self) -> int:
        """Q-table visits of real actions (not the idle pseudo-action): each a learned decision."""
        return sum(n for (_, a), n in self.visits.items() if a != "none")

    @property
    def rate_unchanged(self) -> bool:
        if not self.control_windows:  # one cycle (the CI test): no control, nothing to compare
            return self.rate_bus_lost > 0
        return self.rate.unchanged

    @property
    def faults_injected(self) -> int:
        return len(self.outages) + self.db_locks

    @property
    def faults_reported(self) -> int:
        return sum(o.reported for o in self.outages) + min(self.db_busy_reported, self.db_locks)

    def lines(self) -> list[str]:
        rec = [o.recovered_after_s for o in self.outages if o.recovered_after_s is not None]
        worst = max(rec) if rec else float("nan")
        return [
            f"duration {self.duration_s:.0f} s, {self.cycles} cycles, exit {self.exit_code} after SIGTERM in "
            f"{self.stop_s:.2f} s",
            f"ticks {self.ticks}, missed {self.ticks_missed}",
            f"decisions made {self.decisions_made}, in the database {self.decisions_in_db}",
            f"outages {len(self.outages)} (reported {sum(o.reported for o in self.outages)}, recovered "
            f"{len(rec)}); recovery after return: median {sorted(rec)[len(rec) // 2] if rec else float('nan'):.2f} s,"
            f" worst {worst:.2f} s",
            f"garbage bursts {self.garbage_bursts}, CAN floods {self.can_floods} ({self.can_frames_flooded} frames), "
            f"database locks {self.db_locks} (busy reported {self.db_busy_reported})",
            f"faults injected {self.faults_injected}, reported {self.faults_reported}",
            f"torque after stop {self.torque_after}, tracebacks in the log {self.tracebacks}",
            f"person moved: {', '.join(f'{k} {v}' for k, v in sorted(self.user_moves.items()))}; spoke {self.spoken} "
            f"touched {self.touched}",
            f"decisions a second over the run {self.rate_overall:.2f}",
            *(self.rate.lines() if self.control_windows else
              [f"decision rate while the CAN server is down: {self.rate_bus_lost:.2f}/s (one cycle: no control)"]),
            f"learned decisions: {self.decisions_in_db}, Q-table visits of actions {self.visits_of_actions}; "
            f"behaviours that could not run (not learned): "
            + (", ".join(f"{d} {n}" for d, n in sorted(self.could_not_run.items())) or "0")
            + f"; went on without a failing decoration: {self.decorations_skipped}",
            "decisions in the database by user position: " + ", ".join(
                f"{pos}: " + " ".join(f"{a} {n}" for (p, a), n in sorted(self.visits.items()) if p == pos)
                for pos in sorted({p for p, _ in self.visits})),
            *self.recovery_lines(),
        ]

    @property
    def passed(self) -> bool:
        """The targets: a clean exit, nothing learned lost, every fault reported, every device back
        (touch and LEDs within 1 s of their emulator's return), torque off at the end; with the CAN
        server down the loop's pace within :data:`benchmarks.soak.RATE_TOLERANCE` of the control's and its rate
        too or within 2 standard errors (:mod:`benchmarks.soak_rate`), no behaviour stopped by the
        LEDs or touch (they decorate), every Q-table visit a counted decision."""
        return (self.exit_code == 0 and self.decisions_in_db == self.decisions_made and self.tracebacks == 0
                and self.rate_unchanged and self.visits_of_actions == self.decisions_in_db
                and not any(self.could_not_run.get(d) for d in ("leds", "touch"))
                and self.faults_reported == self.faults_injected
                and all(o.recovered_after_s is not None for o in self.outages)
                and all(o.recovered_after_s < 1.0 for o in self.outages  # type: ignore[operator]
                        if o.emulator in WITHIN_1S and o.recovered_after_s is not None)
                and bool(self.torque_after) and not any(self.torque_after.values()))  # fmt: skip

    def decisions_at(self, position: str, action: str | None = None) -> int:
        return sum(n for (p, a), n in self.visits.items() if p == position and action in (None, a))

    def recovery_lines(self) -> list[str]:
        """Per emulator: how soon its device was back after it served again, and the slow ones."""
        out = []
        for name in sorted({o.emulator for o in self.outages}):
            times = sorted(o.recovered_after_s for o in self.outages if o.emulator == name
                           and o.recovered_after_s is not None)  # fmt: skip
            logged = sorted(o.logged_after_s for o in self.outages if o.emulator == name
                            and o.logged_after_s is not None)  # fmt: skip
            missed = sum(o.emulator == name and o.recovered_after_s is None for o in self.outages)
            unreported = sum(o.emulator == name and not o.reported for o in self.outages)
            if times:
                p95 = times[min(len(times) - 1, int(0.95 * len(times)))]
                slow = sum(t >= 1.0 for t in times)
                out.append(f"  {name}: n {len(times)}, median {times[len(times) // 2]:.2f} s, p95 {p95:.2f} s, "
                           f"max {times[-1]:.2f} s, >= 1 s: {slow}; logged by the loop: median "
                           f"{logged[len(logged) // 2]:.2f} s, max {logged[-1]:.2f} s"
                           + (f"; NOT recovered: {missed}" if missed else "")
                           + (f"; NOT reported: {unreported}" if unreported else ""))  # fmt: skip
            elif missed or unreported:
                out.append(f"  {name}: NOT recovered: {missed}, NOT reported: {unreported}")
        return out
