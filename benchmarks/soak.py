"""The fault soak: ``mini run`` on the whole emulated robot, a person in front of its camera,
while a schedule breaks everything it can.

Used by ``tests/service/test_soak.py`` (one ~40 s cycle) and ``benchmarks/bench_soak.py`` (30 min
of cycles). No device is a fake: the DS325 and the microphone are emulators too
(:mod:`hal_fakes.emulators.robot`). Each cycle kills and restarts the servo bus, each eye, the body
board, the camera and the microphone, and every other cycle the socketcand CAN server itself (the
cycles between are the control of the decision rate); runs the servos for a while
with garbage and bad CRCs on their serial link, floods the CAN bus with frames, and holds the
learning database's write lock for a few seconds; meanwhile the person sits down in front of the
camera, stands up, leaves, speaks (espeak-ng into the microphone) and touches the pads, through the
robot emulator's control actions (what ``mini emu`` does). At the end SIGTERM stops the service.
:func:`run_soak` returns a :class:`~benchmarks.soak_report.SoakReport` of what was measured:
ticks missed, decisions made vs decisions in the database, the decision rate while the CAN bus is
lost against the rest, the time from each device's return to its recovery, faults reported vs
injected, the final torque (read over the wire) and the final learning state.

A device's recovery is the time its driver got it back, which the service's recovery line carries
(``recovered (0.123 s ago)``: the event's own time, before the decision loop logged it between two
ticks), taken back from the line's arrival at the harness; the line's arrival alone (when the loop
saw it) is reported beside it. An emulator's return is when the
harness read its "serving" line (so the figure never counts the emulator's own start-up).
"""

from __future__ import annotations

import random
import re
import signal
import sqlite3
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import can

from benchmarks.soak_rate import TOLERANCE, RateComparison, decisions_ended
from benchmarks.soak_report import Outage, SoakReport
from drivers.dynamixel.bus import DynamixelBus
from drivers.dynamixel.codec import CODECS
from drivers.dynamixel.control_table import X_SERIES
from hal_fakes.emulators.robot import EmulatedRobot

CYCLE_S = 40.0
"""One schedule cycle, in seconds (the offsets below are for this length)."""

FAST_DMS = Path(__file__).resolve().parents[1] / "tests" / "service" / "fast-dms.toml"

DEVICE_OF = {"servos": ("servos",), "eye-left": ("eyes",), "eye-right": ("eyes",), "bodyboard": ("touch", "leds"),
             "can": ("touch", "leds"), "camera": ("camera",), "microphone": ("voice",)}  # fmt: skip
"""Which robot devices an emulator is (the body board is both the touch pads and the LEDs, and so is
the CAN server they are reached through)."""
CAN_DOWN = (24.0, 34.0)
"""When the socketcand server is down in a cycle (the person away, then sitting down at 31 s: the
same script in the control cycles, and nothing else the person does in it: no touch, no word). 10
s: per 5 s span the decisions counted vary from 0 to 15, so 5 s spans in 7 cycles could not tell
20 % apart (a run's two rates were 1.78 and 1.47 a second, the spans' own 0.0-3.1)."""
MIN_GAP_S = 3.0
"""At least this long from a device's return to its next kill (the schedule's gaps are 3-6 s)."""
RATE_TOLERANCE = TOLERANCE
"""The loop's pace with the CAN server down may differ from the rest by this fraction at most, and
its rate too unless within the choices' noise (issue 18: "the loop's decision rate unchanged"; the
LEDs only decorate every action; :mod:`benchmarks.soak_rate`). The rest is the same window of the
cycles in which the server stays up (the control: the same person, the same other faults), so what
the person does at that time is not taken for the bus's effect."""

USER_SCHEDULE = ((0.0, "seated"), (10.0, "room"), (13.0, "seated"), (24.0, "away"), (31.0, "seated"), (36.0, "away"))
"""Where the person is from each offset of a cycle on (seconds)."""
WORLD_EVENTS = ((5.0, "say", "hello Mini, shall we play a game"), (12.0, "touch", "head"),
                (18.0, "say", "well done"), (22.0, "touch", "belly"))  # fmt: skip
"""What the person does (seconds into a cycle). Nothing in :data:`CAN_DOWN`: a touch there reaches
the service in the control cycles only (the board cannot report it while the bus is lost), and a
touch wakes a Sleep, so the two spans' inputs would differ (until 2026-12-18 the belly was touched
at 28 s)."""

MINI = [sys.executable, "-c", "import sys; from mini_hw.cli import main; sys.exit(main())"]


class ServiceLog:
    """The service's stderr, each line stamped with its arrival on the harness's monotonic clock."""

    def __init__(self, proc: subprocess.Popen[str], path: Path) -> None:
        self.proc = proc
        self.path = path
        self.lines: list[tuple[float, str]] = []
        self._cond = threading.Condition()
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        assert self.proc.stderr is not None
        with self.path.open("w", encoding="utf-8") as out:
            for line in self.proc.stderr:
                out.write(line)
                out.flush()  # the file is as current as the harness (a stall is seen in it at once)
                with self._cond:
                    self.lines.append((time.monotonic(), line.rstrip("\n")))
                    self._cond.notify_all()
        with self._cond:
            self._cond.notify_all()

    def wait_for(self, pattern: str, after: float, timeout: float) -> float | None:
        """Arrival time of the first line after ``after`` matching ``pattern`` (None: not within timeout)."""
        regex = re.compile(pattern)
        found: list[float] = []

        def seen() -> bool:
            found[:] = [t for t, line in self.lines if t >= after and regex.search(line)][:1]
            return bool(found) or not self._thread.is_alive()

        with self._cond:
            self._cond.wait_for(seen, timeout)
        return found[0] if found else None

    def lines_matching(self, pattern: str, after: float) -> list[tuple[float, str]]:
        """Arrival time and text of every line already read from ``after`` on matching ``pattern``."""
        regex = re.compile(pattern)
        with self._cond:
            return [(t, line) for t, line in self.lines if t >= after and regex.search(line)]

    def join(self) -> None:
        self._thread.join(10.0)


def torque_over_the_wire(link: Path, ids: tuple[int, ...] = (1, 2, 3, 4, 5)) -> dict[int, int]:
    bus = DynamixelBus("soak-probe", str(link), 1_000_000, CODECS[2], timeout_s=0.1, retries=3)
    bus.open()
    try:
        item = X_SERIES.item("torque_enable")
        return {i: bus.read(i, item.address, item.size)[0] for i in ids}
    finally:
        bus.close()


def flood_can(port: int, frames: int, rng: random.Random) -> int:
    """Another node on the bus sending ``frames`` frames as fast as it can (ids the board never uses)."""
    bus = can.Bus(interface="socketcand", channel="can0", host="127.0.0.1", port=port)
    try:
        for _ in range(frames):
            data = bytes(rng.randrange(256) for _ in range(rng.randrange(9)))
            bus.send(can.Message(arbitration_id=rng.randrange(0x600, 0x7FF), data=data, is_extended_id=False))
    finally:
        bus.shutdown()
    return frames


def hold_db_lock(db: Path, seconds: float, pause: threading.Event) -> None:
    """Another program holding the database's write lock for ``seconds``."""
    other = sqlite3.connect(db, isolation_level=None, timeout=5.0)
    try:
        other.execute("BEGIN EXCLUSIVE")
        pause.wait(seconds)
        other.execute("COMMIT")
    finally:
        other.close()


def run_soak(directory: Path, duration_s: float, *, seed: int = 0, say: Callable[[str], None] = print) -> SoakReport:
    """Run the schedule for ``duration_s`` (whole cycles of :data:`CYCLE_S`), then SIGTERM."""
    rng = random.Random(seed)
    cycles = max(1, round(duration_s / CYCLE_S))
    scale = duration_s / (cycles * CYCLE_S)
    report = SoakReport(duration_s, cycles)
    pause = threading.Event()  # never set: waiting on it is how the schedule waits
    robot = EmulatedRobot(directory).start()
    config = directory / "soak.toml"
    fast = FAST_DMS.read_text()
    config.write_text(robot.config_path.read_text() + "\n" + fast[fast.index("[dms]") :])
    db = directory / "learning.sqlite"
    command = [*MINI, "run", "--config", str(config), "--db", str(db), "--user", "soak", "--seed", str(seed),
               "--save-every", "1", "--log-level", "debug"]  # fmt: skip
    # --log-level debug: the loop's line at each learned decision (its action and end), which the
    # rate comparison times (benchmarks.soak_rate); a few hundred lines a minute.
    # --save-every 1: the service writes at least every second, so each database lock meets a write
    # (a game with a seated user who cannot answer on the web tablet can run for longer than a lock).
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    log = ServiceLog(proc, directory / "service.log")
    person: threading.Thread | None = None
    try:
        if log.wait_for(r"running: user soak", 0.0, 90.0) is None:
            raise RuntimeError("the service did not start:\n" + "\n".join(line for _, line in log.lines))
        t0 = time.monotonic()
        done = threading.Event()

        def at(offset: float, cycle: int) -> None:
            pause.wait(max(0.0, t0 + (cycle * CYCLE_S + offset) * scale - time.monotonic()))

        last_up: dict[str, float] = {}

        def down(name: str, offset: float, cycle: int) -> Outage:
            at(offset, cycle)
            # A schedule running late (restarts under load) must not squeeze a device's outages
            # together: its next kill comes MIN_GAP_S at least after its last return.
            since = max((last_up.get(d, -1e9) for d in DEVICE_OF[name]), default=-1e9)
            pause.wait(max(0.0, since + MIN_GAP_S - time.monotonic()))
            event = Outage(name, time.monotonic())
            robot.kill(name)
            return event

        def up(event: Outage, offset: float, cycle: int, extra: tuple[str, ...] = ()) -> Outage:
            at(offset, cycle)
            robot.start(event.emulator, extra)
            event.up_at = time.monotonic()
            for device in DEVICE_OF[event.emulator]:
                last_up[device] = event.up_at
            report.outages.append(event)
            say(f"  cycle {cycle}: {event.emulator} down {event.up_at - event.down_at:.1f} s")
            return event

        def outage(name: str, off: float, on: float, cycle: int, extra: tuple[str, ...] = ()) -> Outage:
            return up(down(name, off, cycle), on, cycle, extra)

        person = threading.Thread(target=_person, args=(robot, report, cycles, at, done), daemon=True)
        person.start()
        for cycle in range(cycles):
            outage("servos", 2, 6, cycle)
            outage("microphone", 6.5, 8.5, cycle)
            outage("eye-left", 9, 12, cycle)
            outage("servos", 12.5, 13, cycle)  # a short one, seconds away from the bus's other outages
            outage("bodyboard", 14, 17, cycle)
            outage("servos", 19, 20, cycle, ("--garbage-rate", "0.3", "--corrupt-rate", "0.05", "--seed", str(cycle)))
            report.garbage_bursts += 1
            at(21, cycle)
            report.can_frames_flooded += flood_can(robot.can_port, 2000, rng)
            report.can_floods += 1
            # The CAN server dies in every other cycle; in the others the same span is the control.
            killed = bool(cycle % 2) or cycles == 1
            # The span lasts its own length even when the schedule runs late (restarts under load).
            at(CAN_DOWN[0], cycle)
            span = time.monotonic()
            can_down = down("can", CAN_DOWN[0], cycle) if killed else None
            pause.wait(max(0.0, span + (CAN_DOWN[1] - CAN_DOWN[0]) * scale - time.monotonic()))
            (report.lost_windows if killed else report.control_windows).append((span, time.monotonic()))
            if can_down is not None:
                up(can_down, CAN_DOWN[1], cycle)
            at(29, cycle)
            hold_db_lock(db, 3.0 * scale, pause)
            report.db_locks += 1
            outage("eye-right", 33, 36, cycle)
            outage("camera", 36.5, 39.5, cycle)
            at(CYCLE_S, cycle)
        done.set()
        person.join(10.0)
        _measure_outages(report, log)
        with (directory / "outages.txt").open("w", encoding="utf-8") as record:  # to look at afterwards
            for o in report.outages:
                record.write(f"{o.emulator} down {o.down_at - t0:.3f} up {(o.up_at or 0) - t0:.3f} reported "
                             f"{o.reported} recovered_after {o.recovered_after_s} logged_after {o.logged_after_s}\n")
        stop = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        report.exit_code = proc.wait(30)
        out = proc.stdout.read() if proc.stdout is not None else ""
        report.stop_s = time.monotonic() - stop
        log.join()
        _read_results(report, log, out, db)
        report.torque_after = torque_over_the_wire(robot.dir / "servos")
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
        robot.stop()
    return report


def _person(robot: EmulatedRobot, report: SoakReport, cycles: int, at: Callable[[float, int], None],
            done: threading.Event) -> None:  # fmt: skip
    """The person in front of the robot: :data:`USER_SCHEDULE` and :data:`WORLD_EVENTS` every cycle,
    through the robot emulator's control actions (a touch or a word while that emulator is down is
    not made: nobody can touch a board that is off)."""
    plan = sorted([(t, "user", place) for t, place in USER_SCHEDULE] + list(WORLD_EVENTS))
    for cycle in range(cycles):
        for offset, what, arg in plan:
            at(offset, cycle)
            if done.is_set():
                return
            try:
                if what == "user":
                    robot.user_place = arg  # a camera restarted meanwhile shows the person where they are
                    report.user_moves[arg] = report.user_moves.get(arg, 0) + 1
                    robot.place_user(arg)
                elif what == "say":
                    robot.say(arg)
                    report.spoken += 1
                else:
                    robot.touch(arg)
                    report.touched += 1
            except RuntimeError:
                continue  # that emulator is down right now


def _measure_outages(report: SoakReport, log: ServiceLog) -> None:
    """Match each outage with its fault and recovery lines, looking only between its kill and the
    next kill of an emulator of the same device: a line after that belongs to the next outage (an
    unbounded search would take the next outage's recovery for this one's, seconds late)."""
    for i, event in enumerate(report.outages):
        devices = DEVICE_OF[event.emulator]
        later = [o.down_at for o in report.outages[i + 1 :] if set(DEVICE_OF[o.emulator]) & set(devices)]
        until = later[0] if later else float("inf")
        fault = "|".join(rf"{d} fault" for d in devices)
        event.reported = any(event.down_at <= _device_time(arrived, line) < until
                             for arrived, line in log.lines_matching(fault, event.down_at))  # fmt: skip
        if not event.reported:  # already reported failing when it was killed (and not back since)?
            either = "|".join(rf"{d} (fault|recovered)" for d in devices)
            before = [(_device_time(t, line), line) for t, line in log.lines_matching(either, 0.0)]
            before = sorted((t, line) for t, line in before if t < event.down_at)
            event.reported = bool(before) and " fault" in before[-1][1].split(": ", 1)[1][:40]
        if event.up_at is None:
            continue
        back = "|".join(rf"{d} (recovered|available again)" for d in devices)
        # From the kill on: a device can be back before the harness has read the restarted
        # emulator's "serving" line (the board's first heartbeat races its print); that is 0 s.
        # The device's own time decides which outage a recovery ends: a loop busy for seconds logs
        # it late, maybe after the next kill, but the driver had the device back before that.
        log.wait_for(back, event.down_at, 5.0)
        seen = next(((arrived, line) for arrived, line in log.lines_matching(back, event.down_at)
                     if event.down_at <= _device_time(arrived, line) < until), None)  # fmt: skip
        if seen is None:
            continue
        arrived, line = seen
        event.logged_after_s = max(0.0, arrived - event.up_at)
        event.recovered_after_s = max(0.0, _device_time(arrived, line) - event.up_at)


def _device_time(arrived: float, line: str) -> float:
    """When a fault or recovery line's event happened, on the harness's clock: the line ends with
    how long before it was written that was (``(0.123 s ago)``), so at the latest ``arrived`` (when
    the harness read it) minus that (an upper bound: the line's trip through the pipe counts)."""
    ago = re.search(r"\(([\d.]+) s ago\)$", line)
    return arrived if ago is None else arrived - float(ago.group(1))


def _read_results(report: SoakReport, log: ServiceLog, out: str, db: Path) -> None:
    lines = [line for _, line in log.lines]
    report.log_lines = len(lines)
    report.tracebacks = sum("Traceback" in line for line in lines)
    report.db_busy_reported = sum("the database is busy" in line for line in lines)
    for line in lines:
        m = re.search(r"could not run \((\w+):", line)
        if m:
            report.could_not_run[m.group(1)] = report.could_not_run.get(m.group(1), 0) + 1
    report.decorations_skipped = sum(" every action it only decorates" in line for line in lines)
    for line in lines:
        m = re.search(r"stopped: (\d+) ticks \((\d+) missed\)", line)
        if m:
            report.ticks, report.ticks_missed = int(m.group(1)), int(m.group(2))
    _decision_rates(report, log)
    # "user soak: phase P, N decisions in this run, M in all; saved to ...": a new database, so M
    # (what the learning counts, and the database must hold) is N, the runtime's own count.
    m = re.search(r"user soak: phase \S+, (\d+) decisions in this run, (\d+) in all; saved", out)
    report.decisions_made = int(m.group(2)) if m and m.group(1) == m.group(2) else -1
    with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as raw:
        row = raw.execute("SELECT decisions FROM learning_state WHERE user_id = 'soak'").fetchone()
        visits = raw.execute("SELECT position, action, SUM(visits) FROM q_values WHERE user_id = 'soak' "
                             "GROUP BY position, action").fetchall()  # fmt: skip
    report.visits = {(str(p), str(a)): int(n) for p, a, n in visits if n}
    report.decisions_in_db = int(row[0]) if row else -1


def _decision_rates(report: SoakReport, log: ServiceLog) -> None:
    """Decisions a second while the CAN server is down and in the same span of the control cycles,
    from the loop's line at each learned decision (:mod:`benchmarks.soak_rate`), and over the run
    from the service's ``committed ... decisions=N`` lines (one comes every second: ``--save-every 1``)."""
    report.rate = RateComparison.of(decisions_ended(log.lines, "soak"), report.lost_windows, report.control_windows)
    report.rate_bus_lost, report.rate_normal = report.rate.rate_lost, report.rate.rate_control
    commits = [(t, int(m.group(1))) for t, line in log.lines if (m := re.search(r"committed user=soak decisions=(\d+)",
                                                                                   line))]  # fmt: skip
    report.commits = commits
    if len(commits) < 2:
        return
    elapsed = commits[-1][0] - commits[0][0]
    report.rate_overall = (commits[-1][1] - commits[0][1]) / elapsed if elapsed > 0 else 0.0
