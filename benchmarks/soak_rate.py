"""The soak's decision-rate comparison: the CAN server's outage spans against the same spans of the
cycles in which it stays up, like with like.

What a span's rate measures (``docs/performance.md``, the soak of 2026-12-18): on the fast soak
config a Sleep takes ~0.2 s and an Attract attention ~0.8 s (its utterance through espeak-ng and
sox, its wave), and which one the Boltzmann choice takes is a draw on a Q-table that learns all
along. One span's rate therefore swings from 1.3 to 2.6 decisions a second with the mix of the two,
whatever the bus does; a run's 7 outage spans against 8 control spans differed by 24 % (run C)
while each behaviour took the same time in both (0.21 / 0.71 s against 0.22 / 0.72 s). So the
comparison is made twice:

- the loop's **pace**: each decision's time (from the previous decision's end to its own, on the
  service's clock, both in one span) per behaviour, the outage spans' times weighted by the
  control spans' mix of behaviours against the control's own (:meth:`RateComparison.pace_ratio`):
  the same decisions, taken with the bus lost. This is what "the loop's decision rate" is: how
  fast the loop gets through what it chose;
- the **rate** itself, decisions ended a second per span, with the standard error of the
  difference of the means (Welch), so that a difference within the noise of the choices is told
  from one beyond it.

The decisions come from the loop's own DEBUG line at each learned decision (``dms.loop``: ``...
user=U ACTION in (MOTIVATION, POSITION) ended (REASON)``); the soak runs the service with
``--log-level debug`` for it.
"""

from __future__ import annotations

import math
import re
import statistics
from dataclasses import dataclass, field

DECISION_LINE = re.compile(r"\bt=([\d.]+) dms\.loop: t=[\d.]+ user=(\S+) (\w+) in \((\w+), (\w+)\) ended \(")
"""The loop's DEBUG line of a learned decision (the record's own ``t=``: the service's clock)."""

TOLERANCE = 0.2
"""How far the pace, and the rate, with the CAN server down may be from the control's."""


@dataclass(frozen=True)
class Ended:
    """A learned decision's end: when the harness read its line, the service's clock, the action."""

    arrived: float
    t: float
    action: str


def decisions_ended(lines: list[tuple[float, str]], user: str) -> list[Ended]:
    """The learned decisions of ``user`` (the idle pseudo-action ``none`` left out) in the log."""
    out = []
    for arrived, line in lines:
        m = DECISION_LINE.search(line)
        if m and m.group(2) == user and m.group(3) != "none":
            out.append(Ended(arrived, float(m.group(1)), m.group(3)))
    return out


def in_span(ends: list[Ended], span: tuple[float, float]) -> list[Ended]:
    return [e for e in ends if span[0] <= e.arrived < span[1]]


@dataclass
class RateComparison:
    """Decisions in the outage spans (``lost``) and in the control spans, one list per span."""

    lost: list[list[Ended]] = field(default_factory=list)
    control: list[list[Ended]] = field(default_factory=list)
    lost_s: list[float] = field(default_factory=list)
    control_s: list[float] = field(default_factory=list)
    """Each span's length (harness seconds)."""

    @classmethod
    def of(cls, ends: list[Ended], lost: list[tuple[float, float]], control: list[tuple[float, float]]
           ) -> RateComparison:  # fmt: skip
        return cls([in_span(ends, w) for w in lost], [in_span(ends, w) for w in control],
                   [b - a for a, b in lost], [b - a for a, b in control])  # fmt: skip

    # -- the rate ----------------------------------------------------------------------------
    @staticmethod
    def _rates(spans: list[list[Ended]], seconds: list[float]) -> list[float]:
        return [len(s) / d for s, d in zip(spans, seconds, strict=True) if d > 0]

    @property
    def lost_rates(self) -> list[float]:
        return self._rates(self.lost, self.lost_s)

    @property
    def control_rates(self) -> list[float]:
        return self._rates(self.control, self.control_s)

    @property
    def rate_lost(self) -> float:
        return sum(map(len, self.lost)) / sum(self.lost_s) if sum(self.lost_s) else 0.0

    @property
    def rate_control(self) -> float:
        return sum(map(len, self.control)) / sum(self.control_s) if sum(self.control_s) else 0.0

    @property
    def standard_error(self) -> float:
        """Of the difference of the mean span rates (Welch); NaN with fewer than 2 spans a side."""
        a, b = self.lost_rates, self.control_rates
        if len(a) < 2 or len(b) < 2:
            return math.nan
        return math.sqrt(statistics.variance(a) / len(a) + statistics.variance(b) / len(b))

    @property
    def difference_in_se(self) -> float:
        """The mean span rates' difference (lost - control) in standard errors."""
        se = self.standard_error
        if not se > 0:
            return math.nan
        return (statistics.mean(self.lost_rates) - statistics.mean(self.control_rates)) / se

    # -- the pace ----------------------------------------------------------------------------
    @staticmethod
    def times(spans: list[list[Ended]]) -> dict[str, list[float]]:
        """Per action, each decision's time from the previous decision's end (both in one span)."""
        out: dict[str, list[float]] = {}
        for span in spans:
            for before, e in zip(span, span[1:], strict=False):
                out.setdefault(e.action, []).append(e.t - before.t)
        return out

    @property
    def mix(self) -> tuple[dict[str, int], dict[str, int]]:
        """Decisions by action in the outage spans and in the control spans."""
        def count(spans: list[list[Ended]]) -> dict[str, int]:
            c: dict[str, int] = {}
            for e in (e for s in spans for e in s):
                c[e.action] = c.get(e.action, 0) + 1
            return c

        return count(self.lost), count(self.control)

    @property
    def pace_ratio(self) -> float:
        """Time the loop took for the control spans' decisions with the bus down, over the control's
        own time for them: each action's mean time with the bus lost, weighted by how many times
        the control chose it (actions timed in both only). 1.0: the same pace; NaN: nothing to compare."""
        lost, control = self.times(self.lost), self.times(self.control)
        common = [a for a in control if a in lost]
        if not common:
            return math.nan
        weight = {a: len(control[a]) for a in common}
        with_lost = sum(weight[a] * statistics.mean(lost[a]) for a in common)
        own = sum(weight[a] * statistics.mean(control[a]) for a in common)
        return with_lost / own if own > 0 else math.nan

    # -- the verdict -------------------------------------------------------------------------
    @property
    def pace_unchanged(self) -> bool:
        return abs(self.pace_ratio - 1.0) <= TOLERANCE

    @property
    def rate_consistent(self) -> bool:
        """The rates within :data:`TOLERANCE` of each other, or apart by less than 2 standard errors."""
        lost, control = self.rate_lost, self.rate_control
        if control <= 0:
            return False
        return abs(lost - control) <= TOLERANCE * control or abs(self.difference_in_se) < 2.0

    @property
    def unchanged(self) -> bool:
        """Issue 18's "the loop's decision rate unchanged": the same pace for the same decisions,
        and no rate difference beyond the tolerance that the choices' noise cannot explain."""
        return self.pace_unchanged and self.rate_consistent

    def lines(self) -> list[str]:
        lost_t, control_t = self.times(self.lost), self.times(self.control)
        lost_mix, control_mix = self.mix
        per_action = "; ".join(
            f"{a} {statistics.median(lost_t[a]):.2f} s (n {len(lost_t[a])}) vs {statistics.median(control_t[a]):.2f} s "
            f"(n {len(control_t[a])})"
            for a in sorted(set(lost_t) & set(control_t)))  # fmt: skip
        change = self.rate_lost / self.rate_control - 1 if self.rate_control else math.nan
        return [
            f"decision rate: {self.rate_lost:.2f}/s while the CAN server is down, {self.rate_control:.2f}/s in the "
            f"same span of the other cycles ({change:+.0%}"
            f", {self.difference_in_se:+.1f} standard errors); per span, bus down: "
            + " ".join(f"{r:.1f}" for r in self.lost_rates) + "; control: "
            + " ".join(f"{r:.1f}" for r in self.control_rates),
            f"the loop's pace with the bus down, for the control's decisions: {self.pace_ratio - 1:+.1%} time per "
            f"decision ({'within' if self.pace_unchanged else 'NOT within'} {TOLERANCE:.0%}); median time per "
            f"decision, bus down vs control: {per_action}",
            "decisions by action, bus down: " + ", ".join(f"{a} {n}" for a, n in sorted(lost_mix.items()))
            + "; control: " + ", ".join(f"{a} {n}" for a, n in sorted(control_mix.items())),
            f"rate unchanged: {'yes' if self.unchanged else 'NO'}",
        ]  # fmt: skip
