"""``mini vad FILE.wav``: the speech segments voice activity detection finds in a recording."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from mini_hw.cli.argtypes import finite_float

EXIT_USAGE = 2


def register(sub: Any) -> None:
    p = sub.add_parser("vad", help="print the speech segments of a WAV file (webrtcvad or silero)")
    p.add_argument("file", metavar="FILE.wav", help="PCM WAV file (any rate, mono or stereo)")
    p.add_argument("--backend", choices=["webrtcvad", "silero"], default="webrtcvad")
    p.add_argument("--aggressiveness", type=int, default=2, choices=[0, 1, 2, 3], help="webrtcvad only")
    p.add_argument("--threshold", type=finite_float, default=None, help="speech probability (silero; default 0.5)")
    p.add_argument("--start-ms", type=int, default=90, help="start hangover window")
    p.add_argument("--end-hangover-ms", type=int, default=500, help="silence that ends a segment")
    p.add_argument("--min-speech-ms", type=int, default=150, help="drop shorter segments")
    p.add_argument("--json", action="store_true", help="print a JSON list of {start, end} objects")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # Imported here: the CLI must list its commands without numpy-heavy or optional imports.
    from dataclasses import replace

    from drivers.audio.vad import BackendUnavailable, default_segmenter_params, detect_file, make_detector
    from drivers.audio.wav import WavError

    try:
        detector = make_detector(args.backend, aggressiveness=args.aggressiveness)
    except BackendUnavailable as exc:
        print(f"mini vad: {exc}", file=sys.stderr)
        return 1
    try:
        params = replace(
            default_segmenter_params(args.backend),
            start_ms=args.start_ms,
            end_hangover_ms=args.end_hangover_ms,
            min_speech_ms=args.min_speech_ms,
        )
    except ValueError as exc:
        print(f"mini vad: {exc}", file=sys.stderr)
        return EXIT_USAGE
    if args.threshold is not None:
        if args.backend != "silero":
            print("mini vad: --threshold applies to --backend silero (webrtcvad: --aggressiveness)", file=sys.stderr)
            return EXIT_USAGE
        if not 0.0 < args.threshold <= 1.0:
            print(f"mini vad: --threshold must be in (0, 1], got {args.threshold}", file=sys.stderr)
            return EXIT_USAGE
        params = replace(params, threshold=args.threshold, hysteresis=min(params.hysteresis, args.threshold / 2))
    try:
        segments = detect_file(args.file, detector, params)
    except WavError as exc:
        print(f"mini vad: {exc}", file=sys.stderr)
        return EXIT_USAGE
    if args.json:
        print(json.dumps([{"start": round(s.start, 3), "end": round(s.end, 3)} for s in segments]))
    else:
        for s in segments:
            print(f"{s.start:8.3f} {s.end:8.3f}  ({s.duration:.2f} s)")
        print(f"{len(segments)} speech segment(s), backend {args.backend}", file=sys.stderr)
    return 0
