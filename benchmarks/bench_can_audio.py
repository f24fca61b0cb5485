"""Benchmarks of the body board on CAN and of voice activity detection (run by hand).

    python benchmarks/bench_can_audio.py            # everything
    python benchmarks/bench_can_audio.py --quick    # fewer repetitions
    python benchmarks/bench_can_audio.py vad can    # only some parts

- ``vad``: throughput of both VAD backends (audio seconds per wall second, one thread), and the
  frame-level precision/recall of each on espeak-ng speech mixed with white, pink and hum noise at
  several SNRs (the table in docs/performance.md).
- ``can``: round trip from an LED command to the emulator's acknowledgement on python-can's
  ``virtual`` bus, and touch event latency (pad pressed on the emulated board -> event available
  from ``poll_events()``), with and without debouncing.

Times use ``time.perf_counter``; results print as markdown.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import threading
import time
import uuid
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from drivers.audio.evaluation import espeak_available, evaluate, mix, synthesize  # noqa: E402
from drivers.audio.vad import (  # noqa: E402
    SAMPLE_RATE,
    SileroDetector,
    WebRtcDetector,
    default_segmenter_params,
    frame_scores,
)

SENTENCES = [
    ("Hello, is anybody out there? Would you like to play a game with me?", "en-us"),
    ("Hola, ¿alguien quiere jugar conmigo? Me aburro mucho.", "es"),
    ("Touch my head and I will tell you a story.", "en-us"),
    ("Muy bien, ahora es tu turno.", "es"),
    ("I am a little sleepy, I think I will take a nap.", "en-us"),
    ("¿Te gustan los animales? A mí me encantan los perros.", "es"),
]


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def bench_vad(quick: bool) -> None:
    if not espeak_available():
        print("vad: espeak-ng is not installed; skipped")
        return
    utterances = [synthesize(t, v) for t, v in SENTENCES]
    detectors = [
        ("webrtcvad (aggr. 1)", lambda: WebRtcDetector(1)),
        ("webrtcvad (aggr. 3)", lambda: WebRtcDetector(3)),
        ("silero (ONNX)", lambda: SileroDetector()),
    ]

    print("### VAD throughput\n")
    clean = mix(utterances, snr_db=10.0, seed=0)
    seconds = len(clean.audio) / SAMPLE_RATE
    print("| backend | frame | audio s / wall s | per frame |")
    print("| --- | --- | --- | --- |")
    for name, make in detectors:
        det = make()
        reps = 1 if quick else 3
        best = float("inf")
        for _ in range(reps):
            t0 = time.perf_counter()
            scores = frame_scores(det, clean.audio)
            best = min(best, time.perf_counter() - t0)
        print(
            f"| {name} | {det.frame_samples / 16:.0f} ms | {seconds / best:,.0f} | {best / len(scores) * 1e6:.1f} µs |"
        )
    print(f"\n({seconds:.1f} s of audio, best of {1 if quick else 3})\n")

    print("### VAD frame-level precision / recall\n")
    snrs: list[float | None] = [None, 20.0, 10.0, 5.0, 0.0]
    noises = ["white", "pink", "hum"] if not quick else ["white"]
    print("Raw frame decisions (P/R), then hangover segments (P/R), then utterances found as one segment each.\n")
    print("| noise | SNR dB | " + " | ".join(n for n, _ in detectors) + " |")
    print("| --- | --- | " + " | ".join("---" for _ in detectors) + " |")
    for noise in noises:
        for snr in snrs:
            if snr is None and noise != noises[0]:
                continue
            m = mix(utterances, snr_db=snr, noise=noise, seed=11)  # type: ignore[arg-type]
            cells = []
            for _, make in detectors:
                det = make()
                ev = evaluate(det, m, default_segmenter_params(det.name))
                cells.append(
                    f"{ev.frames.precision:.2f}/{ev.frames.recall:.2f} · {ev.segments.precision:.2f}/"
                    f"{ev.segments.recall:.2f} · {ev.utterances_hit}/{len(m.utterances)}"
                )
            label = "clean" if snr is None else noise
            print(f"| {label} | {'∞' if snr is None else f'{snr:g}'} | " + " | ".join(cells) + " |")
    print()


def bench_can(quick: bool) -> None:
    from drivers.bodyboard.leds import CanLeds
    from drivers.bodyboard.link import BodyBoardLink
    from drivers.bodyboard.params import BodyBoardParams
    from drivers.bodyboard.touch import CanTouchParams, CanTouchSensors
    from hal_fakes.emulators.bodyboard import BodyBoardEmulator
    from mini_hw.clock import MonotonicClock
    from mini_hw.devices.leds import RGB

    clock = MonotonicClock()
    channel = f"bench-{uuid.uuid4().hex[:6]}"
    n = 300 if quick else 2000
    print("### Body board on the python-can virtual bus\n")
    with BodyBoardEmulator(channel, clock=clock, poll_s=0.001):
        board = BodyBoardLink(BodyBoardParams(interface="virtual", channel=channel, ack_timeout_s=0.5), clock=clock)
        with board, CanLeds(resource=board) as leds:
            rtt = []
            for i in range(n):
                t0 = time.perf_counter()
                leds.set_mouth(i % 9, RGB(255, 255, 255))
                rtt.append(time.perf_counter() - t0)
        print("| measure | n | median | p95 | p99 | max |")
        print("| --- | --- | --- | --- | --- | --- |")
        print(
            f"| LED command -> ack (set_mouth returns) | {n} | {statistics.median(rtt) * 1e3:.2f} ms | "
            f"{percentile(rtt, 0.95) * 1e3:.2f} ms | {percentile(rtt, 0.99) * 1e3:.2f} ms | {max(rtt) * 1e3:.2f} ms |"
        )
    for debounce in (0.0, 0.03):
        channel = f"bench-{uuid.uuid4().hex[:6]}"
        with BodyBoardEmulator(channel, clock=clock, poll_s=0.001) as emu:
            board = BodyBoardLink(BodyBoardParams(interface="virtual", channel=channel), clock=clock)
            touch = CanTouchSensors(CanTouchParams(debounce_s=debounce), resource=board)
            pause = threading.Event()
            with board, touch:
                lat = []
                for i in range(n // 10 if debounce else n // 4):
                    touch.poll_events()
                    t0 = time.perf_counter()
                    if i % 2 == 0:
                        emu.touch(0)
                    else:
                        emu.release(0)
                    while not touch.poll_events():
                        pause.wait(0.0002)
                    lat.append(time.perf_counter() - t0)
        print(
            f"| touch -> event in poll_events(), debounce {debounce * 1000:.0f} ms | {len(lat)} | "
            f"{statistics.median(lat) * 1e3:.2f} ms | {percentile(lat, 0.95) * 1e3:.2f} ms | "
            f"{percentile(lat, 0.99) * 1e3:.2f} ms | {max(lat) * 1e3:.2f} ms |"
        )
    print()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("parts", nargs="*", choices=["vad", "can", []], default=[])
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    parts = args.parts or ["vad", "can"]
    print(
        f"Machine: {platform.machine()}, {platform.processor() or 'cpu'}, Python {platform.python_version()}, "
        f"{platform.system()} {platform.release()}\n"
    )
    if "vad" in parts:
        bench_vad(args.quick)
    if "can" in parts:
        bench_can(args.quick)


if __name__ == "__main__":
    main()
